// The example plugin: the complete small plugin docs/writing-a-plugin.md walks through.
#include "combmap/plugin.hpp"
#include "count_csv.hpp"
#include "dark_spots.hpp"
#include "synthetic_tiles.hpp"

COMBMAP_PLUGIN("example", "1.0", COMBMAP_STAGE(combmap::example::SyntheticTiles),
               COMBMAP_STAGE(combmap::example::DarkSpots), COMBMAP_STAGE(combmap::example::CountCsv));
