"""The bottom layer: what every other layer may import and which imports none of them
(units, health levels, exit statuses, the CDR field reader, the rules for files people
write, the stop-signal handling).
"""
