# Bearing preset: the seed paper's Table 1 bearing (Timken LM287649D, 5 MW direct drive)
# with the model defaults of docs/model.md (Defaults). SI units; the unit is in the key.
# Every key is optional (a missing key keeps this default); `tdirb ... --set KEY=VALUE`
# overrides one. Each line says the unit, the allowed range and where the value comes from.
# Written from tdirb_ros/core/config.py by render_preset(); a test holds the two equal.

name: 'Timken LM287649D (seed paper, Table 1)'  # label only
bearing_type: 'tdirb'  # one of tdirb|trb|trb_pair|crb; the paper's bearing; trb = one tapered row at z = 0 carrying +Fz, trb_pair = two single tapered bearings at pair_spacing_m, crb = one row of cylindrical rollers without rib
rows: 2  # [-] range 1..2; rows of rollers: tdirb and trb_pair 2, trb 1, crb 1 or 2 (a double-row CRB, its rows at +-row_offset_m)
arrangement: 'X'  # one of X|O; model.md Frames: TDI rows face-to-face ('X')
rollers_per_row: 40  # [-] range 3..500; paper Table 1
inner_raceway_angle_deg: 10.8  # [deg] range 0..45; paper Table 1 (crb: 0)
outer_raceway_angle_deg: 12.5  # [deg] range 0..60; paper Table 1 (crb: 0)
roller_half_angle_deg: 0.85  # [deg] range 0..10; paper Table 1 (crb: 0)
effective_roller_length_m: 0.15875  # [m] range 0..2; paper Table 1
roller_large_diameter_m: 0.08344  # [m] range 0..1; paper Table 1
roller_small_diameter_m: 0.07849  # [m] range 0..1; paper Table 1
inner_contact_large_diameter_m: 1.05515  # [m] range 0..20; paper Table 1
inner_contact_small_diameter_m: 0.99495  # [m] range 0..20; paper Table 1
row_offset_m: 0.1  # [m] range 0..5; large-end faces 90.1 mm from the row centre plus a ~20 mm central rib (plausible 0.095-0.130 m)
pair_spacing_m: null  # [m] range 0..20; trb_pair only (required there): axial distance between the two bearings' roller centres
roller_diameter_m: null  # [m] range 0..1; catalogue front end: mean roller diameter D_we; with pitch_diameter_m it replaces the four Table-1 diameters (roller length = L_we)
pitch_diameter_m: null  # [m] range 0..40; catalogue front end: pitch diameter D_pw of the roller centres
youngs_modulus_pa: 208000000000.0  # [Pa] range 1e+09..1e+12; paper Table 1
poisson_ratio: 0.3  # [-] range 0..0.5; paper Table 1
slices: 30  # [-] range 2..400; 30 slices are within 0.2 % of 120 in case (a) (check C9)
crown_profile: 'iso_log'  # one of iso_log|lundberg|johns_gohar|flat|none|table; paper uses a fully logarithmic roller (ISO/TS 16281)
crown_table: null  # [m] range 0..0.001; crown_profile 'table' only: the drop of each contact (the range) at positions along the roller from its centre (towards +s), as [[s, drop], ...] or the path of a two-column CSV (relative to the YAML file); linear between the points, which must span every slice centre
crown_factor: 0.00045  # [-] range 0..0.01; ISO/TS 16281 value for tapered rollers
crown_design_load_n: 100000.0  # [N] range 0..1e+09; our choice: ~ peak roller load of paper case (a); used only by the lundberg and johns_gohar crowns
stiffness_law: 'palmgren'  # one of palmgren|iso; Palmgren/Harris K1 = (3.84e-5)^(-10/9)
friction_coefficient: 0.2  # [-] range 0..1; mu_z,max calibrated to the paper case (a)
friction_mobilisation_load_n: 1000.0  # [N] range 0..1e+07; our choice: under light bearing loads a roller carrying Q < Q_m has the share 1 - (1 - Q/Q_m)^3 of the raceway friction (docs/model.md, Departures); about the load at which a crowned roller's contact spans the 2 mu h_D its friction couple needs; 0 = the paper's full mu always
light_load_n: 10000.0  # [N] range 0..1e+09; our choice: the bearing load (F_ref) below which friction mobilisation applies, fully at no load, fading linearly to none at this load; the paper's law has an equilibrium from about 3 kN on for the paper bearing
flange_contact_height_m: 0.025  # [m] range 0..1; ~0.6 x D_max/2, usual TRB practice
roller_end_radius_m: null  # [m] range 0..1000; default 0.9 x (apex distance + L_r/2)
flange_contact_constant: null  # [N/m^1.5] range 0..1e+30; default (4/3) E* sqrt(R_s), sphere on flat
raceway_clearance_m: 0.0  # [m] range -0.001..0.001; zero clearance (paper: zero axial preload); negative = interference (preload)
flange_gap_m: 0.0  # [m] range -0.001..0.001; zero rib gap
axial_end_play_m: null  # [m] range -0.002..0.002; trb_pair only: axial end play e_a of the shaft between the two bearings, converted exactly through the kinematics to the per-contact play (in place of raceway_clearance_m); null = none; negative = preload
diametral_clearance_m: null  # [m] range -0.002..0.002; crb only: diametral operating clearance s_d, a play of s_d/4 at each contact (ISO/TS 16281 eq. 38); null = none; negative = preload
first_roller_azimuth_rad: 0.0  # [rad] range -6.28319..6.28319; roller 0 at the bottom (psi = 0)
dynamic_rating_n: null  # [N] range 0..1e+10; catalogue C_r of the whole bearing (trb_pair: of each of the two); null = computed by ISO 281 (L10r scales with C_r^4: use the manufacturer's value)
static_rating_n: null  # [N] range 0..1e+10; catalogue C_0r; null = computed by ISO 76 (information only)
rating_factor_bm: 1.1  # [-] range 0.5..2; ISO 281:2007 Table 1, tapered and cylindrical roller bearings (owner to confirm)
rotating_ring: 'inner'  # one of inner|outer; the ring that rotates relative to the load; the paper: shaft and inner ring rotate
edge_factor: 'eq60'  # one of eq60|none; ISO/TS 16281 eq. (60) lamina edge-stress factor, or none
static_reference_pressure_pa: 4000000000.0  # [Pa] range 1e+08..1e+10; ISO 76: roller bearings, centre of the most loaded contact
fatigue_threshold_pa: 1500000000.0  # [Pa] range 1e+08..1e+10; ISO 281:2007 C_u: 1500 MPa maximum Hertz stress (owner to confirm)
