# Skylab data published in the DISCUS paper, "Natural frequencies of an orbiting space
# station", typed once, as printed. Read by discus_ros/core/skylab_paper.py (which
# tools/build_skylab.py, tools/skylab_report.py and test/test_skylab.py use). Not a station
# model: the model built from it is config/skylab.yaml (docs/skylab.md).
format_version: 1
name: Skylab, Tables 1 and 2 of the DISCUS paper

# Table 1, "Mass properties of the Skylab": weight (kg) and moments of inertia about the
# interface with the supporting module, in kg-sec^2-m (kgf m s^2; x 9.80665 for kg m^2).
# key: the name used by the reconstruction; count: how many the station has (paper text,
# "Flexible Modules").
table1:
- {key: OWS, object: MDA/AM/OWS, count: 1,
   mass_kg: 58252, inertia_kgf_m_s2: [36716, 345231, 347093]}
- {key: ATM, object: 'ATM (with Deployment Arm, without Solar Arrays, Canister)', count: 1,
   mass_kg: 6212, inertia_kgf_m_s2: [2994, 2923, 2126]}
- {key: CSM, object: CSM, count: 1,
   mass_kg: 12340, inertia_kgf_m_s2: [2244, 23276, 23511]}
- {key: Canister, object: ATM Canister, count: 1,
   mass_kg: 2745, inertia_kgf_m_s2: [407, 415, 177]}
- {key: ATM_SA, object: ATM Solar Array (Typical), count: 4,
   mass_kg: 368, inertia_kgf_m_s2: [1027, 1027, 2026]}
- {key: OWS_SA, object: OWS Solar Array System (Typical), count: 2,
   mass_kg: 876, inertia_kgf_m_s2: [3547, 1423, 4941]}

# Paper text: "The ranges of natural frequencies for the modules cantilevered at the
# interface with the space station" (Hz).
cantilever_ranges_hz:
  OWS Solar Array: [0.404, 4.811]
  ATM Solar Array: [0.224, 2.696]
  Canister: [1.192, 7.730]

# Table 2, "Skylab modes and frequencies": the 65 lowest elastic modes. The paper prints a
# description once per group of rows; here every row carries its group's description.
table2:
- {mode: 1, frequency_hz: 0.217, description: ATM Solar Array Bending}
- {mode: 2, frequency_hz: 0.227, description: ATM Solar Array Bending}
- {mode: 3, frequency_hz: 0.228, description: ATM Solar Array Bending}
- {mode: 4, frequency_hz: 0.232, description: ATM Solar Array Bending}
- {mode: 5, frequency_hz: 0.382, description: OWS Solar Array Bending}
- {mode: 6, frequency_hz: 0.384, description: OWS Solar Array Bending}
- {mode: 7, frequency_hz: 0.532, description: OWS Solar Array Twisting}
- {mode: 8, frequency_hz: 0.533, description: OWS Solar Array Twisting}
- {mode: 9, frequency_hz: 0.746, description: OWS Solar Array Bending}
- {mode: 10, frequency_hz: 0.746, description: OWS Solar Array Bending}
- {mode: 11, frequency_hz: 0.770, description: OWS Solar Array Bending}
- {mode: 12, frequency_hz: 0.770, description: OWS Solar Array Bending}
- {mode: 13, frequency_hz: 0.801, description: ATM Solar Array Bending}
- {mode: 14, frequency_hz: 0.836, description: ATM Solar Array Bending}
- {mode: 15, frequency_hz: 0.841, description: ATM Solar Array Bending}
- {mode: 16, frequency_hz: 0.842, description: ATM Solar Array Bending}
- {mode: 17, frequency_hz: 0.958, description: ATM Solar Array Twisting}
- {mode: 18, frequency_hz: 0.963, description: ATM Solar Array Twisting}
- {mode: 19, frequency_hz: 0.963, description: ATM Solar Array Twisting}
- {mode: 20, frequency_hz: 0.963, description: ATM Solar Array Twisting}
- {mode: 21, frequency_hz: 0.983, description: ATM Twisting}
- {mode: 22, frequency_hz: 1.072, description: ATM Solar Array Bending}
- {mode: 23, frequency_hz: 1.086, description: ATM Solar Array Bending}
- {mode: 24, frequency_hz: 1.088, description: ATM Solar Array Bending}
- {mode: 25, frequency_hz: 1.090, description: ATM Solar Array Bending}
- {mode: 26, frequency_hz: 1.095, description: OWS Solar Array Twisting}
- {mode: 27, frequency_hz: 1.095, description: OWS Solar Array Twisting}
- {mode: 28, frequency_hz: 1.102, description: OWS Solar Array Twisting}
- {mode: 29, frequency_hz: 1.102, description: OWS Solar Array Twisting}
- {mode: 30, frequency_hz: 1.102, description: OWS Solar Array Twisting}
- {mode: 31, frequency_hz: 1.102, description: OWS Solar Array Twisting}
- {mode: 32, frequency_hz: 1.185, description: Canister Rotation}
- {mode: 33, frequency_hz: 1.314, description: OWS Solar Array Bending}
- {mode: 34, frequency_hz: 1.316, description: OWS Solar Array Bending}
- {mode: 35, frequency_hz: 1.356, description: Canister Rotation}
- {mode: 36, frequency_hz: 1.424, description: CSM Rotation}
- {mode: 37, frequency_hz: 1.485, description: CSM Rotation}
- {mode: 38, frequency_hz: 1.604, description: ATM Solar Array Bending}
- {mode: 39, frequency_hz: 1.616, description: ATM Solar Array Bending}
- {mode: 40, frequency_hz: 1.622, description: ATM Solar Array Bending}
- {mode: 41, frequency_hz: 1.628, description: ATM Solar Array Bending}
- {mode: 42, frequency_hz: 1.923, description: ATM Rotation}
- {mode: 43, frequency_hz: 2.338, description: OWS Solar Array Bending}
- {mode: 44, frequency_hz: 2.341, description: OWS Solar Array Bending}
- {mode: 45, frequency_hz: 2.765, description: ATM Rotation}
- {mode: 46, frequency_hz: 3.008, description: ATM Solar Array Twisting}
- {mode: 47, frequency_hz: 3.009, description: ATM Solar Array Twisting}
- {mode: 48, frequency_hz: 3.009, description: ATM Solar Array Twisting}
- {mode: 49, frequency_hz: 3.010, description: ATM Solar Array Twisting}
- {mode: 50, frequency_hz: 3.687, description: OWS Solar Array Bending}
- {mode: 51, frequency_hz: 3.687, description: OWS Solar Array Bending}
- {mode: 52, frequency_hz: 4.072, description: Canister}
- {mode: 53, frequency_hz: 4.321, description: OWS Solar Array Bending}
- {mode: 54, frequency_hz: 4.326, description: OWS Solar Array Bending}
- {mode: 55, frequency_hz: 4.389, description: Canister Z-Translation}
- {mode: 56, frequency_hz: 4.410, description: OWS Solar Array Bending}
- {mode: 57, frequency_hz: 4.413, description: OWS Solar Array Bending}
- {mode: 58, frequency_hz: 4.471, description: OWS Solar Array Bending}
- {mode: 59, frequency_hz: 4.472, description: OWS Solar Array Bending}
- {mode: 60, frequency_hz: 4.797, description: OWS Solar Array Twisting}
- {mode: 61, frequency_hz: 4.797, description: OWS Solar Array Twisting}
- {mode: 62, frequency_hz: 4.801, description: OWS Solar Array Twisting}
- {mode: 63, frequency_hz: 4.801, description: OWS Solar Array Twisting}
- {mode: 64, frequency_hz: 4.811, description: OWS Solar Array Twisting}
- {mode: 65, frequency_hz: 4.811, description: OWS Solar Array Twisting}
