/**/supervisor:
  ros__parameters:
    absolute_limit: 150.0
    absolute_limit: 100.0
