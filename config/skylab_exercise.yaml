# Crew exercise on Skylab: a treadmill-like footfall force on the OWS floor for 30 s
# (docs/random-vibration.md). discus random --scenario config/skylab_exercise.yaml ...
format_version: 1
events:
  - {time: 0.0, wrench: {frame: OWS, file: skylab_exercise_force.csv}}
