# Bearing preset: a pair of single tapered roller bearings on one main shaft, 'O' arrangement.
# An example, not a catalogue bearing: each bearing is one row of the seed paper's TDIRB
# (same rollers and raceway angles, given here through the catalogue-style front end), the two
# 1.2 m apart. SI units; every key not given keeps its default (see paper_tdirb.yaml for the
# full list with units, ranges and sources). The type's own defaults apply: ISO/TS 16281
# stiffness and no friction.
name: 'example: two single TRBs (paper row geometry), O, 1.2 m apart'
bearing_type: 'trb_pair'
arrangement: 'O'
pair_spacing_m: 1.2              # axial distance between the two rows of rollers
rollers_per_row: 40              # Z
roller_diameter_m: 0.080965      # D_we, mean roller diameter
pitch_diameter_m: 1.104572       # D_pw, pitch diameter of the roller centres
effective_roller_length_m: 0.15875   # L_we
inner_raceway_angle_deg: 10.8    # alpha_i
outer_raceway_angle_deg: 12.5    # alpha_o
roller_half_angle_deg: 0.85      # (alpha_o - alpha_i) / 2
