# Calibrated by: discus calibrate skylab_initial.yaml --targets skylab_targets.yaml
# RMS difference to the targets: 2.28 %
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
- name: ATM
  group: ATM
  parent: OWS
  mass: 6212.0
  center_of_mass: [0.0, 0.0, 1.2]
  inertia: [29361.110099999998, 28664.837949999997, 20848.937899999997, 0.0, 0.0, 0.0]
  longitudinal_axis: z
  interface:
    position: &id009 [8.0, 0.0, 2.5]
    rpy: [0.0, 0.0, 0.0]
    stiffness: [20000000.0, 20000000.0, 20000000.0, 3900591.576582822, 13369914.709095558, 941395.6169315893]
- name: CSM
  group: CSM
  parent: OWS
  mass: 12340.0
  center_of_mass: [3.0, 0.0, 0.0]
  inertia: [22006.1226, 228259.58539999998, 230564.14815, 0.0, 0.0, 0.0]
  longitudinal_axis: x
  interface:
    position: [12.0, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]
    stiffness: [30000000.0, 30000000.0, 30000000.0, 43000000.0, 13013769.24023403, 15388131.92468014]
appendages:
- name: ATM_SA_1
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [0.5656854249492381, 0.565685424949238, 4.5]
    rpy: [0.0, 0.0, 0.7853981633974483]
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
    frequency_scale: [1.0075250582029365, 1.0482818604426638, 1.001984721652795, 1.178245552511443, 1.0412092953081753,
      0.21929641020563126]
- name: ATM_SA_2
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [-0.565685424949238, 0.5656854249492381, 4.5]
    rpy: [0.0, 0.0, 2.356194490192345]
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
    frequency_scale: [1.0075250582029365, 1.0482818604426638, 1.001984721652795, 1.178245552511443, 1.0412092953081753,
      0.21929641020563126]
- name: ATM_SA_3
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [-0.5656854249492381, -0.565685424949238, 4.5]
    rpy: [0.0, 0.0, 3.9269908169872414]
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
    frequency_scale: [1.0075250582029365, 1.0482818604426638, 1.001984721652795, 1.178245552511443, 1.0412092953081753,
      0.21929641020563126]
- name: ATM_SA_4
  group: ATM Solar Array
  parent: ATM
  mount:
    position: [0.5656854249492379, -0.5656854249492381, 4.5]
    rpy: [0.0, 0.0, 5.497787143782138]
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
    frequency_scale: [1.0075250582029365, 1.0482818604426638, 1.001984721652795, 1.178245552511443, 1.0412092953081753,
      0.21929641020563126]
- name: OWS_SA_1
  group: OWS Solar Array
  parent: OWS
  mount:
    position: [-6.0, 3.3, 0.0]
    rpy: [0.0, 0.0, 1.5707963267948966]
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
    frequency_scale: [1.2788385937336482, 0.9999369112901253, 7.3960692253102485, 0.6770015678179033,
      0.6849463346110016, 0.3359333470481146, 0.41243023531159156, 0.40034188189717357, 0.2933381082043252,
      0.5415640292045961, 1.2383534008216768, 0.9883534418438105, 0.6918195206287513, 0.8022909173233882,
      0.6817790794429577, 0.6751429107786482, 0.6006907612306778, 1.0, 0.5355220792807494, 1.0, 1.0,
      1.0, 1.0, 1.0]
- name: OWS_SA_2
  group: OWS Solar Array
  parent: OWS
  mount:
    position: [-6.0, -3.3, 0.0]
    rpy: [0.0, 0.0, -1.5707963267948966]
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
    frequency_scale: [1.2788385937336482, 0.9999369112901253, 7.3960692253102485, 0.6770015678179033,
      0.6849463346110016, 0.3359333470481146, 0.41243023531159156, 0.40034188189717357, 0.2933381082043252,
      0.5415640292045961, 1.2383534008216768, 0.9883534418438105, 0.6918195206287513, 0.8022909173233882,
      0.6817790794429577, 0.6751429107786482, 0.6006907612306778, 1.0, 0.5355220792807494, 1.0, 1.0,
      1.0, 1.0, 1.0]
- name: Canister
  group: Canister
  parent: ATM
  mount:
    position: [0.0, 0.0, 1.2]
    rpy: [0.0, 0.0, 0.0]
  mass: 2745.0
  center_of_mass: [0.0, 0.0, 0.0]
  inertia: [3991.30655, 4069.7597499999997, 1735.77705, 0.0, 0.0, 0.0]
  modes:
    frequencies_hz: [1.192, 1.3757821792372376, 3.9017577133313877, 4.466167803556033, 6.0, 7.73]
    participation:
    - [0.0, 0.0, 0.0, 63.17362914496048, 0.0, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 63.79147885121491, 0.0]
    - [0.0, 0.0, 0.0, 0.0, 0.0, 41.66057455550751]
    - [0.0, 0.0, 52.39012788684525, 0.0, 0.0, 0.0]
    - [52.39012788684525, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [0.0, 52.39012788684525, 0.0, 0.0, 0.0, 0.0]
    labels: [Rotation, Rotation, Twisting, Z-Translation, X-Translation, Y-Translation]
    damping_ratios: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
load_points:
- name: csm_docking_port
  parent: OWS
  position: [12.0, 0.0, 0.0]
- name: atm_interface
  parent: OWS
  position: *id009
