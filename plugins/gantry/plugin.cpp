// The gantry plugin: every source of tiles (simulated, recorded, live) emits the same Tile
// messages and scan boundaries.
#include "combmap/plugin.hpp"
#include "folder_recorder.hpp"
#include "folder_source.hpp"
#include "live_source.hpp"
#include "rosbag_recorder.hpp"
#include "rosbag_source.hpp"
#include "ros_live_source.hpp"
#include "sim_source.hpp"

COMBMAP_PLUGIN("gantry", "1.0",
               COMBMAP_STAGE(combmap::gantry::SimulatedGantry),
               COMBMAP_STAGE(combmap::gantry::LiveGantry),
               COMBMAP_STAGE(combmap::gantry::FolderSource),
               COMBMAP_STAGE(combmap::gantry::FolderRecorder),
               COMBMAP_STAGE(combmap::gantry::RosbagSource),
               COMBMAP_STAGE(combmap::gantry::RosLiveSource),
               COMBMAP_STAGE(combmap::gantry::RosbagRecorder));
