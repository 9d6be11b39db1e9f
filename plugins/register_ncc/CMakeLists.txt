combmap_add_plugin(register_ncc
  SOURCES ncc_scan.cpp plugin.cpp
  LIBRARIES combmap::registration
  TESTS ncc_scan_test.cpp
  TEST_LIBRARIES combmap::registration_testing)
if(COMBMAP_BUILD_BENCH)
  add_executable(combmap_bench_registration bench_registration.cpp)
  target_link_libraries(combmap_bench_registration PRIVATE combmap::registration combmap::sim fmt::fmt)
endif()
