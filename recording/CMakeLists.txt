# combmap::recording — the folder recording's manifest CSV (include/combmap/recording/): written by
# gantry.record_folder and gantry.live, read by gantry.folder and combmap_bench_map --replay.
file(GLOB combmap_recording_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_recording SHARED ${combmap_recording_sources})
add_library(combmap::recording ALIAS combmap_recording)
target_include_directories(combmap_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_recording PUBLIC combmap::framework PRIVATE fmt::fmt)

if(COMBMAP_BUILD_TESTS)
  combmap_add_library_tests(combmap::recording PREFIX recording LINK combmap::testkit)
endif()
