# combmap_add_plugin(<name> SOURCES ... [TESTS ...] [LIBRARIES ...] [TEST_LIBRARIES ...]
#                    [TEST_ENVIRONMENT VAR=value ...] [OUTPUT_DIR dir])
#
# Builds plugins/<name>/ as one shared object, combmap_plugin_<name>.so, in the build's plugin
# directory, and (with TESTS) one doctest executable whose cases ctest runs as
# "plugin.<name>: <case>" (labels plugin, and unit/slow/ros: cmake/CombmapTesting.cmake).
# The sources are compiled once, into an object library that both the .so and the test use,
# so tests can reach a stage's internals as well as load it through the registry.
function(combmap_add_plugin name)
  cmake_parse_arguments(P "" "OUTPUT_DIR" "SOURCES;TESTS;LIBRARIES;TEST_LIBRARIES;TEST_ENVIRONMENT" ${ARGN})
  if(NOT P_OUTPUT_DIR)
    set(P_OUTPUT_DIR ${COMBMAP_PLUGIN_OUTPUT_DIR})
    set(P_DEFAULT_DIR ON)
  endif()
  set(objs combmap_${name}_objects)
  add_library(${objs} OBJECT ${P_SOURCES})
  target_link_libraries(${objs} PUBLIC combmap::framework ${P_LIBRARIES})
  # Benchmarks and tools that link the objects include the plugin's headers by name.
  target_include_directories(${objs} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  # Only the descriptor leaves the .so; a test that links the same objects sees no clash.
  set_target_properties(${objs} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                        POSITION_INDEPENDENT_CODE ON)  # also where the consumer of the package did not ask for it

  set(plugin combmap_plugin_${name})
  add_library(${plugin} MODULE $<TARGET_OBJECTS:${objs}>)
  target_link_libraries(${plugin} PRIVATE ${objs})
  set_target_properties(${plugin} PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${P_OUTPUT_DIR})
  set_property(GLOBAL APPEND PROPERTY COMBMAP_PLUGINS ${plugin})
  if(P_DEFAULT_DIR)
    # Installed with the package (cmake/CombmapInstall.cmake); test-only plugins have their own dirs.
    set_property(GLOBAL APPEND PROPERTY COMBMAP_DEFAULT_DIR_PLUGINS ${plugin})
  endif()

  if(P_TESTS AND COMBMAP_BUILD_TESTS)
    set(test combmap_test_plugin_${name})
    add_executable(${test} ${P_TESTS})
    target_link_libraries(${test} PRIVATE ${objs} combmap::testkit ${P_TEST_LIBRARIES})
    add_dependencies(${test} ${plugin})
    combmap_discover_tests(${test} PREFIX plugin.${name} LABELS plugin WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                           ENVIRONMENT "COMBMAP_PLUGIN_PATH=" ${P_TEST_ENVIRONMENT})
  endif()
endfunction()

# Targets that must be built before anything loads plugins at run time (the CLI, tests).
function(combmap_depends_on_plugins target)
  get_property(plugins GLOBAL PROPERTY COMBMAP_PLUGINS)
  if(plugins)
    add_dependencies(${target} ${plugins})
  endif()
endfunction()
