# Input contract of cell_descriptor.onnx (training/descriptor/train.py); read by describe_cells.xresnet
format: combmap_cell_descriptor_v1
input_size_px: 48     # square grey crop, resized with INTER_AREA
crop_mm: 15.9         # crop side on the comb, centred on the cell
mean: 0.5              # input = (pixel / 255 - mean) / std
std: 0.25
embedding: 64           # output, NOT normalised: L2-normalise in the caller
