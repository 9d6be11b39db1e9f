// A shared object named like a plugin that exports no descriptor.
extern "C" __attribute__((visibility("default"))) int combmap_something_else() { return 42; }
