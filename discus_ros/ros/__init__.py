"""
The ROS 2 edge: messages, QoS, parameters, managed nodes and what the nodes share.

Import from the modules (each one idea): ``convert`` (numpy <-> messages, the one place
messages are built and read) with ``cdr`` (serialized messages read and written without
message objects) and ``introspection`` (any message by name, for the command line's ROS
tools); ``qos``; ``parameters`` (declared parameter tables and their checks);
``managed_node`` (the lifecycle state machine of both nodes); ``loader`` (a node's model,
checked, built off the executor); ``diagnostics`` (status summaries, throttled warnings);
``failures`` (one-line errors, guarded callbacks); ``main`` (a node executable's
``main()``); ``ticker`` (the integration thread's clock and fair lock); ``taken_input``
(messages taken from a subscription by the integration thread); ``graph_watch`` (same-name
nodes, incompatible QoS); ``marker_publishers`` (RViz markers of the station and its modes).
This package imports no node (:mod:`discus_ros.nodes`).
"""
