# Bearing preset: a small single-row cylindrical roller bearing without rib (NU type), N305-like.
# The published example of the open-source ISO16281 project (github.com/ISO16281): Z = 6,
# D_we = 9.0 mm, D_pw = 43.5 mm, L_we = 13.6 mm, no profile, 10 um radial (diametral)
# clearance, 40 slices, E = 210 GPa, nu = 0.3, C = 31.5 kN; under Fx = 1 kN only the roller at
# 0 deg is loaded there. SI units; every key not given keeps its default (see paper_tdirb.yaml
# for the full list). The type's defaults apply: ISO/TS 16281 stiffness, no friction, no rib.
# With one roller loaded, y and tilt_x have no stiffness: prescribe them (0) for that case.
name: 'example: N305-like CRB (ISO16281 project)'
bearing_type: 'crb'
rollers_per_row: 6               # Z
roller_diameter_m: 0.009         # D_we
pitch_diameter_m: 0.0435         # D_pw
effective_roller_length_m: 0.0136    # L_we
crown_profile: 'none'            # no profile
diametral_clearance_m: 10.0e-6   # s_d: a play of s_d/4 at each contact
slices: 40
youngs_modulus_pa: 210.0e9
poisson_ratio: 0.3
dynamic_rating_n: 31500.0        # C_r
