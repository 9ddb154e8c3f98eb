# ROS 2 parameter file of response_node for 1 kHz output (docs/performance.md, "1 kHz output").
# Use: discus run response_node --ros-args --params-file config/response_1khz.yaml
#      (ros2 run discus_ros response_node --ros-args --params-file <share>/config/response_1khz.yaml)
# One aggregated load message per output, the per-child WrenchStamped loads, the poses and the
# modal state every 10th output (staggered), and a catch-up of 10 outputs: a wake-up up to 10 ms
# late costs no output. Every parameter is described in docs/ros.md.
/**/modal_response:
  ros__parameters:
    rate_hz: 1000.0            # integration rate on the node clock (Hz)
    publish_rate_hz: 1000.0    # output rate (Hz)
    load_array: true           # every interface load of an output in interface_loads_array
    loads_every: 10            # interface_loads/<child> at every 10th output
    poses_every: 10            # module_poses at every 10th output
    state_every: 10            # modal_state at every 10th output
    output_catch_up: 10        # outputs due at a late wake-up published oldest first, up to 10
    wrench_input: integration_thread   # the integration thread takes the wrench messages
