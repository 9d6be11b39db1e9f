# The open-cell YOLO shipped until 2026-12-18 (models/cell_yolo.md, "The previous (open-cell) model"), kept for the thesis's open_only variant.
format: combmap_yolo_v1
input_width_px: 768
input_height_px: 448
classes: [fully_visible, partially_occluded]
