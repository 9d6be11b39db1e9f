# test model (wrong input size), made by training/classifier/make_test_models.py
format: combmap_cell_classifier_v1
input_size_px: 64
crop_mm: 10.6
mean: 0.5
std: 0.25
classes: [egg, larva, capped_brood, pollen, nectar, honey, other]
output: probabilities
