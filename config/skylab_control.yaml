# Skylab with a representative attitude loop at the OWS (docs/control.md): the packaged model
# (base: skylab.yaml) with a control: section. The gains put the rigid-body attitude modes at
# 0.01 Hz with a damping ratio of 0.7 about each OWS axis, from Skylab's inertia about its
# centre of mass (7.45e5, 6.44e6, 6.51e6 kg m^2): kp = I w^2, kd = 2 zeta w I, and a slow
# integral, ki = kp w / 10 (w = 2 pi 0.01 rad/s). Sensor and actuator (CMGs) both on the OWS:
# a collocated loop. config/skylab_control_atm.yaml moves the sensor to the ATM.
#   discus modes config/skylab_control.yaml --closed-loop
#   discus csi config/skylab_control.yaml --loop attitude --scale bandwidth --gain-factor 1:10:19
format_version: 1
base: skylab.yaml
name: Skylab with an attitude loop at the OWS
control:
  - name: attitude
    sensor: OWS
    actuator: OWS
    kp: [2.94e3, 2.54e4, 2.57e4]        # N m/rad
    kd: [6.55e4, 5.67e5, 5.72e5]        # N m s/rad
    ki: [18.5, 160.0, 161.0]            # N m/(rad s)
sensors:
  - {name: ows_imu, frame: OWS}
  - {name: atm_imu, frame: ATM}
  - {name: atm_array_tip, frame: ATM_SA_1/tip}
