# A docking on Skylab (docs/scenarios.md): the Rescue_CSM (a CSM-class vehicle, 12.3 t) captures
# at the MDA radial port at 0.03 m/s, 10 s into the run; the OWS wings start turning at orbital
# rate (2 pi / 5,600 s) 20 s later. Run: discus simulate --scenario config/skylab_docking.yaml
# --duration 60 --json. Times in s, velocities in the interface frame (the vehicle's x axis
# points out of the port, so a closing vehicle moves along -x).
format_version: 1
events:
  - time: 10.0
    dock: Rescue_CSM
    velocity: [-0.03, 0.0, 0.0, 0.0, 0.0, 0.0]
  - time: 30.0
    articulate: {appendage: OWS_SA_1, rate: 0.00112, until: 60.0}
  - time: 30.0
    articulate: {appendage: OWS_SA_2, rate: 0.00112, until: 60.0}
