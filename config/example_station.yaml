# A small example station in the discus_ros model format (docs/model-format.md).
# SI units: m, kg, s, rad, N/m, N m/rad.
format_version: 1
name: Example station
modules:
  - name: Core                      # primary module: no parent, free in space
    group: Core Module
    mass: 20000.0
    center_of_mass: [0.0, 0.0, 0.0]
    inertia: [40000.0, 180000.0, 180000.0, 0.0, 0.0, 0.0]   # about the frame origin
    longitudinal_axis: x
  - name: Lab
    group: Laboratory
    parent: Core
    mass: 8000.0
    center_of_mass: [3.0, 0.0, 0.0]           # in the Lab frame
    inertia: [9000.0, 100000.0, 100000.0, 0.0, 0.0, 0.0]    # about the Lab frame origin
    longitudinal_axis: x
    interface:
      position: [6.0, 0.0, 0.0]               # Lab frame origin (interface point) in Core frame
      rpy: [0.0, 0.0, 0.0]
      stiffness: [2.0e8, 1.0e8, 1.0e8, 5.0e8, 2.0e8, 2.0e8]  # diagonal, child frame
  - name: Arm
    group: Robot Arm
    parent: Lab
    mass: 500.0
    center_of_mass: [2.0, 0.0, 0.0]
    inertia: [20.0, 2700.0, 2700.0, 0.0, 0.0, 0.0]
    longitudinal_axis: x
    interface:
      position: [4.0, 0.0, 1.5]
      rpy: [0.0, -1.5707963267948966, 0.0]    # arm frame x axis points along Lab +z
      stiffness:                              # full 6x6, symmetric positive definite
        - [5.0e6, 0.0, 0.0, 0.0, 0.0, 0.0]
        - [0.0, 5.0e6, 0.0, 0.0, 0.0, 1.0e6]
        - [0.0, 0.0, 5.0e6, 0.0, -1.0e6, 0.0]
        - [0.0, 0.0, 0.0, 2.0e6, 0.0, 0.0]
        - [0.0, 0.0, -1.0e6, 0.0, 2.0e6, 0.0]
        - [0.0, 1.0e6, 0.0, 0.0, 0.0, 2.0e6]
appendages:
  # Two 10 m x 2 m solar wings of 100 kg, cantilevered on the Core at +y and -y. Their first
  # cantilever modes (uniform beam and shaft closed forms, mass-normalised) are given with the
  # participation factors [int phi dm (3), int x cross phi dm (3)] about the mount point.
  - name: WingA
    group: Solar Wing
    parent: Core
    mount: {position: [0.0, 3.0, 0.0], rpy: [0.0, 0.0, 1.5707963267948966]}
    mass: 100.0
    center_of_mass: [5.0, 0.0, 0.0]           # appendage frame: x along the wing
    inertia: [33.333, 3333.33, 3366.66, 0.0, 0.0, 0.0]
    modes:
      frequencies_hz: [0.5, 1.6, 2.2]
      labels: [Bending, In-Plane Bending, Twisting]
      participation:
        - [0.0, 0.0, 7.8299, 0.0, -56.8826, 0.0]   # out-of-plane bending (z)
        - [0.0, 7.8299, 0.0, 0.0, 0.0, 56.8826]    # in-plane bending (y)
        - [0.0, 0.0, 0.0, 5.1980, 0.0, 0.0]        # torsion about x
      damping_ratios: [0.005, 0.005, 0.005]
    nodes:
      - name: tip
        position: [10.0, 0.0, 0.0]
        shapes:                                     # [tx, ty, tz, rx, ry, rz] per mode
          - [0.0, 0.0, 0.2, 0.0, -0.0275, 0.0]
          - [0.0, 0.2, 0.0, 0.0, 0.0, 0.0275]
          - [0.0, 0.0, 0.0, 1.0954, 0.0, 0.0]
  - name: WingB
    group: Solar Wing
    parent: Core
    mount: {position: [0.0, -3.0, 0.0], rpy: [0.0, 0.0, -1.5707963267948966]}
    mass: 100.0
    center_of_mass: [5.0, 0.0, 0.0]
    inertia: [33.333, 3333.33, 3366.66, 0.0, 0.0, 0.0]
    modes:
      frequencies_hz: [0.5, 1.6, 2.2]
      labels: [Bending, In-Plane Bending, Twisting]
      participation:
        - [0.0, 0.0, 7.8299, 0.0, -56.8826, 0.0]
        - [0.0, 7.8299, 0.0, 0.0, 0.0, 56.8826]
        - [0.0, 0.0, 0.0, 5.1980, 0.0, 0.0]
      damping_ratios: [0.005, 0.005, 0.005]
load_points:
  - name: docking_port
    parent: Lab
    position: [8.0, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]
