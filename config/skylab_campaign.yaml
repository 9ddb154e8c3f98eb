# A dispersed docking campaign on Skylab (docs/campaigns.md): the Rescue_CSM (12.3 t) captures
# at the MDA radial port 10 s into a 100 s run, at three closing speeds, with and without a
# lateral miss velocity (a grid of 6 cases, 20 dispersed runs each). Dispersed: the capture
# interface's stiffness and the vehicle's mass, the CSM and ATM interfaces, the OWS wing and
# canister frequencies. Run: discus campaign config/skylab_campaign.yaml -o skylab_runs
# --workers 2, then discus campaign report skylab_runs.
format_version: 1
name: Skylab docking dispersions
model: skylab.yaml
seed: 20261215
samples: 20
duration: 100.0
dt: 0.005
damping: 0.005
dispersions:
  - {parameter: 'stiffness:Rescue_CSM', distribution: log-normal, median: 1.0, sigma: 0.2}
  - {parameter: 'mass:Rescue_CSM', distribution: normal, mean: 1.0, sigma: 0.05}
  - {parameter: 'stiffness:CSM', distribution: log-normal, median: 1.0, sigma: 0.15}
  - {parameter: 'stiffness:ATM:rx', distribution: normal, mean: 1.0, sigma: 0.1}
  - {parameter: 'frequency:OWS_SA_1', distribution: uniform, low: 0.9, high: 1.1}
  - {parameter: 'frequency:OWS_SA_2', distribution: uniform, low: 0.9, high: 1.1}
  - {parameter: 'frequency:Canister:1', distribution: normal, mean: 1.0, sigma: 0.05}
cases:
  - name: capture
    grid:
      speed: [0.02, 0.03, 0.05]
      miss: [0.0, 0.005]
    events:
      - time: 10.0
        dock: Rescue_CSM
        velocity: ['-${speed}', '${miss}', 0.0, 0.0, 0.0, 0.0]
record:
  frequencies: 10
  interface_loads: true
  pose_deflections: [OWS_SA_1/tip, ATM_SA_1/tip]
