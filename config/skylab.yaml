# Calibrated by: discus calibrate skylab_initial.yaml --targets skylab_targets.yaml
# RMS difference to the targets: 1.63 %
format_version: 1
name: Skylab (reconstructed from the DISCUS paper)
notes: Built by tools/build_skylab.py; sources and assumptions in docs/skylab.md.
modules:
- name: OWS
  group: OWS/AM/MDA
  mass: 58252.0
  center_of_mass: [0.0, 0.0, 0.0]
  inertia: [360060.9614, 3385559.58615, 3403819.5684499997, 0.0, 0.0, 0.0]
  longitudinal_axis: x
  geometry:
  - type: cylinder
    radius: 3.3
    length: 14.7
    axis: x
    position: [-6.0, 0.0, 0.0]
  - type: cylinder
    radius: 3.3
    length: 1.2
    axis: x
    position: [1.95, 0.0, 0.0]
  - type: cylinder
    radius: 1.52
    length: 4.2
    axis: x
    position: [4.65, 0.0, 0.0]
  - type: cylinder
    radius: 1.52
    length: 5.25
    axis: x
    position: [9.375, 0.0, 0.0]
- name: ATM
  group: ATM
  parent: OWS
  mass: 6212.0
  center_of_mass: [0.0, 0.0, 1.2]
  inertia: [29361.110099999998, 28664.837949999997, 20848.937899999997, 0.0, 0.0, 0.0]
  longitudinal_axis: z
  geometry:
  - type: cylinder
    radius: 1.7
    length: 2.4
    axis: z
    position: [0.0, 0.0, 1.6]
  interface:
    position: &id009 [8.0, 0.0, 2.5]
    rpy: [0.0, 0.0, 0.0]
    stiffness:
    - [20000000.0, 0.0, 0.0, 0.0, -3720496.6101354705, 0.0]
    - [0.0, 20000000.0, 0.0, 6244460.316347961, 0.0, 0.0]
    - [0.0, 0.0, 20000000.0, 0.0, 0.0, 0.0]
    - [0.0, 6244460.316347961, 0.0, 5857206.473291336, 0.0, 0.0]
    - [-3720496.6101354705, 0.0, 0.0, 0.0, 13083969.918916224, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.0, 861019.1074402084]
- name: CSM
  group: CSM
  parent: OWS
  mass: 12340.0
  center_of_mass: [3.0, 0.0, 0.0]
  inertia: [22006.1226, 228259.58539999998, 230564.14815, 0.0, 0.0, 0.0]
  longitudinal_axis: x
  geometry: &id010
  - type: cylinder
    radius: 1.3
    length: 3.2
    axis: x
    position: [1.6, 0.0, 0.0]
  - type: cylinder
    radius: 1.95
    length: 7.5
    axis: x
    position: [6.95, 0.0, 0.0]
  - type: cylinder
    radius: 1.0
    length: 1.0
    axis: x
    position: [11.2, 0.0, 0.0]
  interface:
    position: [12.0, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]
    stiffness: [30000000.0, 30000000.0, 30000000.0, 43000000.0, 12982377.35568813, 15241762.242734946]
appendages:
- name: ATM_SA_1
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [0.0, 0.0, 3.0]
    rpy: [0.0, 0.0, 0.7853981633974483]
  geometry:
    type: panel
    outline:
    - [0.0, -1.25, 0.0]
    - [12.665193091011629, -1.25, 0.0]
    - [12.665193091011629, 1.25, 0.0]
    - [0.0, 1.25, 0.0]
  beam:
    length: 12.665193091011629
    mass_per_length: 29.056011807760452
    mass_moments_per_length: &id001 [15.13333948320857, 10.840190040010887]
    EI_in_plane: 119794.69800638681
    EI_out_of_plane: 1605348.2728693897
    GJ: 61435.16782766826
    elements: 20
    mode_count: &id002 {in_plane: 2, out_of_plane: 2, torsion: 2}
    labels: &id003 {in_plane: Bending, out_of_plane: Bending}
    damping_ratio: 0.01
    nodes: &id004
    - {name: mid, x: 6.332596545505814}
    - {name: tip, x: 12.665193091011629}
    frequency_scale: [1.0075250582029365, 1.0495529334524143, 1.0020147053568225, 1.1914598740246332,
      1.041189153223686, 0.21908528206657468]
- name: ATM_SA_2
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [-0.0, 0.0, 3.0]
    rpy: [0.0, 0.0, 2.356194490192345]
  geometry:
    type: panel
    outline:
    - [0.0, -1.25, 0.0]
    - [12.665193091011629, -1.25, 0.0]
    - [12.665193091011629, 1.25, 0.0]
    - [0.0, 1.25, 0.0]
  beam:
    length: 12.665193091011629
    mass_per_length: 29.056011807760452
    mass_moments_per_length: *id001
    EI_in_plane: 119794.69800638681
    EI_out_of_plane: 1605348.2728693897
    GJ: 61435.16782766826
    elements: 20
    mode_count: *id002
    labels: *id003
    damping_ratio: 0.01
    nodes: *id004
    frequency_scale: [1.0075250582029365, 1.0495529334524143, 1.0020147053568225, 1.1914598740246332,
      1.041189153223686, 0.21908528206657468]
- name: ATM_SA_3
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [-0.0, -0.0, 3.0]
    rpy: [0.0, 0.0, 3.9269908169872414]
  geometry:
    type: panel
    outline:
    - [0.0, -1.25, 0.0]
    - [12.665193091011629, -1.25, 0.0]
    - [12.665193091011629, 1.25, 0.0]
    - [0.0, 1.25, 0.0]
  beam:
    length: 12.665193091011629
    mass_per_length: 29.056011807760452
    mass_moments_per_length: *id001
    EI_in_plane: 119794.69800638681
    EI_out_of_plane: 1605348.2728693897
    GJ: 61435.16782766826
    elements: 20
    mode_count: *id002
    labels: *id003
    damping_ratio: 0.01
    nodes: *id004
    frequency_scale: [1.0075250582029365, 1.0495529334524143, 1.0020147053568225, 1.1914598740246332,
      1.041189153223686, 0.21908528206657468]
- name: ATM_SA_4
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [0.0, -0.0, 3.0]
    rpy: [0.0, 0.0, 5.497787143782138]
  geometry:
    type: panel
    outline:
    - [0.0, -1.25, 0.0]
    - [12.665193091011629, -1.25, 0.0]
    - [12.665193091011629, 1.25, 0.0]
    - [0.0, 1.25, 0.0]
  beam:
    length: 12.665193091011629
    mass_per_length: 29.056011807760452
    mass_moments_per_length: *id001
    EI_in_plane: 119794.69800638681
    EI_out_of_plane: 1605348.2728693897
    GJ: 61435.16782766826
    elements: 20
    mode_count: *id002
    labels: *id003
    damping_ratio: 0.01
    nodes: *id004
    frequency_scale: [1.0075250582029365, 1.0495529334524143, 1.0020147053568225, 1.1914598740246332,
      1.041189153223686, 0.21908528206657468]
- name: OWS_SA_1
  group: OWS Solar Array
  parent: OWS
  mount:
    position: [-6.0, 3.3, 0.0]
    rpy: [0.0, 0.0, 1.5707963267948966]
  geometry:
    type: panel
    outline:
    - [0.0, -4.5, 0.0]
    - [10.892059305178897, -4.5, 0.0]
    - [10.892059305178897, 4.5, 0.0]
    - [0.0, 4.5, 0.0]
  articulation:
    axis: [1.0, 0.0, 0.0]
    angle: 0.0
  beam:
    length: 10.892059305178897
    mass_per_length: 80.42556283029825
    mass_moments_per_length: &id005 [1268.1409582880644, 13.05505423867745]
    EI_in_plane: 590004.2282695766
    EI_out_of_plane: 2011731.6506939982
    GJ: 688301.6651902354
    elements: 24
    mode_count: &id006 {in_plane: 11, out_of_plane: 4, torsion: 9}
    labels: &id007 {in_plane: Bending, out_of_plane: Bending}
    damping_ratio: 0.01
    nodes: &id008
    - {name: mid, x: 5.4460296525894485}
    - {name: tip, x: 10.892059305178897}
    frequency_scale: [1.2788199362276942, 0.99991847250508, 7.3960692253102485, 0.6559383015848863, 0.6893343821048297,
      0.3420934306004421, 0.412452867750163, 0.40034151427233605, 0.29148044769833187, 0.5415647772527974,
      1.2383534008216768, 0.9875161354396245, 0.6918317375749882, 0.8029521349773474, 0.6817773310871655,
      0.6751388308109023, 0.6006877323712707, 1.0, 0.5355348242410902, 1.0, 1.0, 1.0, 1.0, 1.0]
- name: OWS_SA_2
  group: OWS Solar Array
  parent: OWS
  mount:
    position: [-6.0, -3.3, 0.0]
    rpy: [0.0, 0.0, -1.5707963267948966]
  geometry:
    type: panel
    outline:
    - [0.0, -4.5, 0.0]
    - [10.892059305178897, -4.5, 0.0]
    - [10.892059305178897, 4.5, 0.0]
    - [0.0, 4.5, 0.0]
  articulation:
    axis: [1.0, 0.0, 0.0]
    angle: 0.0
  beam:
    length: 10.892059305178897
    mass_per_length: 80.42556283029825
    mass_moments_per_length: *id005
    EI_in_plane: 590004.2282695766
    EI_out_of_plane: 2011731.6506939982
    GJ: 688301.6651902354
    elements: 24
    mode_count: *id006
    labels: *id007
    damping_ratio: 0.01
    nodes: *id008
    frequency_scale: [1.2788199362276942, 0.99991847250508, 7.3960692253102485, 0.6559383015848863, 0.6893343821048297,
      0.3420934306004421, 0.412452867750163, 0.40034151427233605, 0.29148044769833187, 0.5415647772527974,
      1.2383534008216768, 0.9875161354396245, 0.6918317375749882, 0.8029521349773474, 0.6817773310871655,
      0.6751388308109023, 0.6006877323712707, 1.0, 0.5355348242410902, 1.0, 1.0, 1.0, 1.0, 1.0]
- name: Canister
  group: Canister
  parent: ATM
  mount:
    position: [0.0, 0.0, 1.2]
    rpy: [0.0, 0.0, 0.0]
  mass: 2745.0
  center_of_mass: [0.0, 0.0, 0.0]
  inertia: [3991.30655, 4069.7597499999997, 1735.77705, 0.0, 0.0, 0.0]
  geometry:
    type: cylinder
    radius: 1.05
    length: 3.6
    axis: z
    position: [0.0, 0.0, 0.3]
  modes:
    frequencies_hz: [1.192, 1.3765749822437767, 3.900278218113504, 4.466047775490613, 6.0, 7.73]
    participation:
    - [0.0, 0.0, 0.0, 63.17362914496048, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 63.79147885121491, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.0, 41.66057455550751]
    - [0.0, 0.0, 52.39012788684525, 0.0, 0.0, 0.0]
    - [52.39012788684525, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [0.0, 52.39012788684525, 0.0, 0.0, 0.0, 0.0]
    labels: [Rotation, Rotation, Twisting, Z-Translation, X-Translation, Y-Translation]
    damping_ratios: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
  nodes:
  - name: center
    position: [0.0, 0.0, 0.0]
    shapes:
    - [0.0, 0.0, 0.0, 0.015827806848101027, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.015674507285403008, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.0, 0.024001109218207205]
    - [0.0, 0.0, 0.01908565678937896, 0.0, 0.0, 0.0]
    - [0.01908565678937896, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [0.0, 0.01908565678937896, 0.0, 0.0, 0.0, 0.0]
  - name: top
    position: [0.0, 0.0, 1.8]
    shapes:
    - [0.0, -0.02849005232658185, 0.0, 0.015827806848101027, 0.0, 0.0]
    - [0.028214113113725414, 0.0, 0.0, 0.0, 0.015674507285403008, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.0, 0.024001109218207205]
    - [0.0, 0.0, 0.01908565678937896, 0.0, 0.0, 0.0]
    - [0.01908565678937896, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [0.0, 0.01908565678937896, 0.0, 0.0, 0.0, 0.0]
load_points:
- name: csm_docking_port
  parent: OWS
  position: [12.0, 0.0, 0.0]
- name: atm_interface
  parent: OWS
  position: *id009
- name: mda_radial_port
  parent: OWS
  position: &id011 [10.0, 0.0, -1.5]
  rpy: &id012 [0.0, 1.5707963267948966, 0.0]
vehicles:
- name: Rescue_CSM
  group: Rescue CSM
  parent: OWS
  mass: 12340.0
  center_of_mass: [3.0, 0.0, 0.0]
  inertia: [22006.1226, 228259.58539999998, 230564.14815, 0.0, 0.0, 0.0]
  longitudinal_axis: x
  geometry: *id010
  interface:
    position: *id011
    rpy: *id012
    stiffness: [30000000.0, 30000000.0, 30000000.0, 43000000.0, 13000000.0, 14000000.0]
