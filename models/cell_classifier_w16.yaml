# Written by training/classifier/train.py: how to feed cell_classifier.onnx.
# pixel value v in [0,255] -> (v / 255 - mean) / std; input [N,1,size,size]; output softmax.
format: combmap_cell_classifier_v1
input_size_px: 128
crop_mm: 10.6
mean: 0.513348865
std: 0.196253851
classes: [egg, larva, capped_brood, pollen, nectar, honey, other]
output: probabilities
