# Shared ROS 2 parameter file of the discus_ros nodes (launch/discus.launch.py, `discus launch`).
# `/**/name` matches the node in any namespace. model_file is left out on purpose: each node then
# uses the packaged Skylab model; set it here (absolute path) or with -p model_file:=...
# Every parameter is described in docs/ros.md (and by `ros2 param describe`).
/**/modal_server:
  ros__parameters:
    autostart: true            # configure and activate at start (false: wait for a manager)
    max_modes: 0               # elastic modes computed (0: all)
    max_frequency_hz: 0.0      # cut-off in Hz (0: none)
    animate_mode: 0            # elastic mode animated on mode_markers (from 1; 0: off)
    animation_rate_hz: 10.0    # rate of mode_markers (Hz)
    animation_period_s: 2.0    # one oscillation cycle shown over this time (s)
    animation_scale: 0.0       # magnification of the mode shape (0: automatic)
    configuration: ''          # configuration served ('': the file's; dock=V;angle:A=RAD)
    follow_configuration: true # the dock, undock and joint_states topics set configuration
    articulation_step: 0.0175  # a joint moving further than this (rad) changes the angle served

/**/modal_response:
  ros__parameters:
    autostart: true            # configure and activate at start (false: wait for a manager)
    rate_hz: 100.0             # integration rate on the node clock (Hz)
    publish_rate_hz: 0.0       # output rate (Hz; 0: rate_hz)
    damping_ratio: -1.0        # modal damping ratio (negative: the model file's, else 0.005)
    max_modes: 0               # retained elastic modes (0: all)
    max_frequency_hz: 0.0      # retained up to this frequency (Hz; 0: no limit)
    residual_correction: true  # static contribution of the truncated modes in the loads
    pose_reference: primary    # module_poses in the primary's body frame (or mean_axes)
    wrench_timeout_s: 1.0      # a wrench older than this stops acting (s)
    max_stamp_lead_s: 1.0      # wrenches stamped further ahead than this are dropped (s)
    marker_rate_hz: 0.0        # rate of deformation_markers (Hz; 0: off; 10 for RViz)
    deformation_scale: 100.0   # magnification of the drawn elastic deformation
    marker_surfaces: false     # deformation_markers with the meshes of panels (costly)
    articulation_step: 0.0175  # largest angle (rad) between re-syntheses of a driven appendage
    max_change_lead_s: 60.0    # a docking stamped further ahead than this is refused (s)
    # QoS overrides, read at configure (docs/ros.md, "QoS"); the topic is the resolved name:
    # qos_overrides:
    #   /wrench:
    #     subscription:
    #       reliability: best_effort   # e.g. a GNC stack publishing with sensor-data QoS
    #       depth: 100
