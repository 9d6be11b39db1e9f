# combmap::filter — the temporal Bayes filter (docs/filter.md, docs/method.md §4.7): state list,
# transition and sensor models, per-cell and batch filtering, the confusion-matrix CSV. The map
# plugin, the filter_bayes plugin and `combmap filter` / `combmap eval classification` use it.
file(GLOB combmap_filter_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_filter SHARED ${combmap_filter_sources})
add_library(combmap::filter ALIAS combmap_filter)
target_include_directories(combmap_filter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_filter PUBLIC combmap::framework PRIVATE fmt::fmt)

if(COMBMAP_BUILD_TESTS)
  combmap_add_library_tests(combmap::filter PREFIX filter WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
endif()
