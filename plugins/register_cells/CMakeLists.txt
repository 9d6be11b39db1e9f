combmap_add_plugin(register_cells
  SOURCES tile_to_tile.cpp plugin.cpp
  LIBRARIES combmap::registration
  TESTS tile_to_tile_test.cpp
  TEST_LIBRARIES combmap::sim)

# The benchmark times the descriptor net's code directly (describe_cells' objects): built only when
# that plugin is (-DCOMBMAP_PLUGINS).
if(COMBMAP_BUILD_BENCH AND TARGET combmap_describe_cells_objects)
  add_executable(combmap_bench_register_cells bench_register_cells.cpp)
  target_link_libraries(combmap_bench_register_cells PRIVATE combmap::registration combmap_describe_cells_objects combmap::sim fmt::fmt)
endif()
