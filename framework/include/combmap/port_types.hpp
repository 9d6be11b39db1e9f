#pragma once
// Names of the vocabulary types that travel on ports. A plugin defining its own message type
// puts a COMBMAP_PORT_TYPE line beside it in a header both producer and consumer include.

#include "combmap/cell_observation.hpp"
#include "combmap/correspondences.hpp"
#include "combmap/detection.hpp"
#include "combmap/map.hpp"
#include "combmap/packet.hpp"
#include "combmap/scan.hpp"
#include "combmap/tile.hpp"

COMBMAP_PORT_TYPE(combmap::Tile, "Tile");
COMBMAP_PORT_TYPE(combmap::Detections, "Detections");
COMBMAP_PORT_TYPE(combmap::CellDescriptors, "CellDescriptors");
COMBMAP_PORT_TYPE(combmap::CellClasses, "CellClasses");
COMBMAP_PORT_TYPE(combmap::Correspondences, "Correspondences");
COMBMAP_PORT_TYPE(combmap::CombMap, "CombMap");
COMBMAP_PORT_TYPE(combmap::ScanBoundary, "ScanBoundary");
