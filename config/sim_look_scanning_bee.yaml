# The simulator's look measured against real IR gantry tiles (docs/simulator.md, "A measured
# look"): gantry.sim / `combmap eval calibration --sim-params` parameters. Chosen on the five
# Scanning Bee training tiles (eval/real-marks/scanning-bee-train: image_1, 150, 198, 250, 759)
# with `combmap eval calibration`, checked on the three marked test tiles. The simulator's
# defaults stay the look the shipped models were trained on; give this file to a dataset export
# (`combmap dataset export --params config/sim_look_scanning_bee.yaml`) to train on the measured look.
bee_level_shift: -38       # real bees are as dark as open cells (grey 93-103), the default ones near the walls
wing_level: 170            # folded wings a little darker than the default 205
bee_soften_mm: 0.15        # bees above the focal plane, hairy and moving: softer than the default 0.06
bee_coverage: 0.65         # 57-66 % of the training tiles' cells lie under bees
larva_level: 120           # open interiors are not brighter than the walls in IR (sheen 0.1-2.8 %)
nectar_glints: false
capping_level_jitter: 6    # capping / wall varies 1.00-1.21 between tiles (0.87-0.93 on the test tiles)
noise_sigma: 1.7           # measured noise 0.41-0.49 grey levels after the JPEG round trip
illumination_gradient: 0.6 # illumination range over the walls 0.33-0.63
lens_distortion: true      # the Scanning Bee camera's plumb-bob model (corners / centre 0.94-0.96)
defocus_sigma_min_mm: 0.01 # edges as sharp as 0.042-0.052 mm (Gaussian sd)
defocus_sigma_max_mm: 0.05
