# A reboost-like burn on Skylab: 1,780 N (four 445 N thrusters) along the station's long
# axis at the CSM docking port for 20 s (docs/random-vibration.md).
format_version: 1
events:
  - {time: 5.0, wrench: {frame: csm_docking_port, value: [-1780.0, 0, 0, 0, 0, 0], until: 25.0}}
