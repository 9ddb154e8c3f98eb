# The attitude loop of config/skylab_control.yaml with its sensor on the ATM (the telescope's
# own attitude reference), the actuator (CMGs) still on the OWS: a non-collocated loop across
# the deployment arm, under the ATM solar arrays (docs/control.md).
#   discus csi config/skylab_control_atm.yaml --loop attitude --scale bandwidth --gain-factor 1:10:19
format_version: 1
base: skylab_control.yaml
name: Skylab with an attitude loop, sensor on the ATM
control:
  - name: attitude
    sensor: ATM
    actuator: OWS
    kp: [2.94e3, 2.54e4, 2.57e4]
    kd: [6.55e4, 5.67e5, 5.72e5]
    ki: [18.5, 160.0, 161.0]
