# Settings of the two Faster R-CNN graphs beside this file (training/frcnn/export.py).
format: combmap-frcnn-1
backbone_onnx: cell_frcnn_r18_backbone.onnx
box_head_onnx: cell_frcnn_r18_box_head.onnx
num_classes: 3
fpn_channels: 64
size_divisible: 32
roi_output_size: 7
roi_sampling_ratio: 2
min_size: 378
max_size: 672
image_mean: [0.5355319976806641, 0.5355319976806641, 0.5355319976806641]
image_std: [0.17933142185211182, 0.17933142185211182, 0.17933142185211182]
anchor_sizes: [16, 32, 64, 128, 256]
aspect_ratios: [0.5, 1.0, 2.0]
rpn_pre_nms_top_n: 1000
rpn_post_nms_top_n: 1000
rpn_nms_thresh: 0.7
rpn_score_thresh: 0.0
box_score_thresh: 0.05
box_nms_thresh: 0.5
box_detections_per_img: 1000
