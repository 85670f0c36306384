/**/supervisor:
  ros__parameters:
    absolute_limit: 150.0
    debounce: 0.5: 1
