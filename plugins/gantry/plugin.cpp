// The gantry plugin: every source of tiles (simulated, recorded, live) emits the same Tile
// messages and scan boundaries.
#include "combmap/plugin.hpp"
#include "sim_source.hpp"

COMBMAP_PLUGIN("gantry", "1.0", COMBMAP_STAGE(combmap::gantry::SimulatedGantry));
