# Written by training/yolo/train.py: the input cell_yolo.onnx was exported at and its classes.
format: combmap_yolo_v1
input_width_px: 768
input_height_px: 448
classes: [fully_visible, partially_occluded]
