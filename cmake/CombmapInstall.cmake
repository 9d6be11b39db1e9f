# Install rules, the CMake package (find_package(combmap) for plugins built outside this tree) and
# the Debian package (`cpack -G DEB` in the build directory). docs/install.md says how to use them.
#
#   bin/combmap                              the CLI
#   lib/libcombmap_*.so                      the framework (plugin SDK) and the libraries the CLI and plugins use
#                                            (a new shared library goes on the list below; the package test runs the CLI)
#   lib/combmap/plugins/combmap_plugin_*.so  every plugin but the example (docs/writing-a-plugin.md builds that one)
#   include/combmap/                         the framework's headers
#   lib/cmake/combmap/                       combmapConfig.cmake, the exported combmap::framework, CombmapPlugin.cmake
#   share/combmap/{models,pipelines,config}  models with their cards, the shipped pipelines, RViz config
#   share/combmap/{package.xml,launch,scripts}  the ROS package (roslaunch combmap live.launch)
#
# Everything is found relative to libcombmap_framework.so (install_paths.hpp), so the tree works
# under any prefix: no build or source path is compiled in.
include(CMakePackageConfigHelpers)

set(combmap_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/combmap)
set(combmap_plugin_dir ${CMAKE_INSTALL_LIBDIR}/combmap/plugins)

install(TARGETS combmap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set_target_properties(combmap PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

set_target_properties(combmap_framework PROPERTIES EXPORT_NAME framework INSTALL_RPATH "$ORIGIN")
install(TARGETS combmap_framework EXPORT combmapTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/framework/include/combmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(lib combmap_eval combmap_sim combmap_registration combmap_filter combmap_viewer combmap_review combmap_detection
            combmap_imaging combmap_classifier combmap_recording)
  if(TARGET ${lib})
    set_target_properties(${lib} PROPERTIES INSTALL_RPATH "$ORIGIN")
    install(TARGETS ${lib} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  endif()
endforeach()

get_property(combmap_all_plugins GLOBAL PROPERTY COMBMAP_DEFAULT_DIR_PLUGINS)
foreach(plugin IN LISTS combmap_all_plugins)
  if(NOT plugin STREQUAL "combmap_plugin_example")
    set_target_properties(${plugin} PROPERTIES INSTALL_RPATH "$ORIGIN/../..")
    install(TARGETS ${plugin} LIBRARY DESTINATION ${combmap_plugin_dir})
  endif()
endforeach()

# Models with their cards and configs (training checkpoints .pt/.pth stay in the source tree).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/combmap/models
        FILES_MATCHING PATTERN "*.onnx" PATTERN "*.yaml" PATTERN "*.md" PATTERN "*.csv" PATTERN "*.json")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/pipelines/ DESTINATION ${CMAKE_INSTALL_DATADIR}/combmap/pipelines)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/combmap/config)
# share/combmap is the ROS package "combmap" (docs/ros-live.md): roslaunch combmap live.launch.
install(FILES ${PROJECT_SOURCE_DIR}/package.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/combmap)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/launch/ DESTINATION ${CMAKE_INSTALL_DATADIR}/combmap/launch)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/combmap_node DESTINATION ${CMAKE_INSTALL_DATADIR}/combmap/scripts)

install(EXPORT combmapTargets NAMESPACE combmap:: DESTINATION ${combmap_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/combmapConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/combmapConfig.cmake INSTALL_DESTINATION ${combmap_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/combmapConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/combmapConfig.cmake ${PROJECT_BINARY_DIR}/combmapConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/CombmapPlugin.cmake DESTINATION ${combmap_cmake_dir})

# The Debian package: runtime dependencies from the binaries (dpkg-shlibdeps); plugin authors also
# need the -dev packages the framework's headers include.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME combmap)
set(CPACK_PACKAGE_VENDOR "combmap")
set(CPACK_PACKAGE_CONTACT "combmap developers <combmap@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_STRIP_FILES TRUE)  # the build is RelWithDebInfo; the package ships without debug info
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${CMAKE_LIBRARY_OUTPUT_DIRECTORY})
set(CPACK_DEBIAN_PACKAGE_SUGGESTS
    "cmake, g++, libopencv-dev, libeigen3-dev, libyaml-cpp-dev, libfmt-dev, libboost-filesystem-dev, rviz, python3-roslaunch")
set(CPACK_DEBIAN_COMPRESSION_TYPE gzip)  # fast to build in CI; Debian 12's dpkg reads it
include(CPack)

if(COMBMAP_BUILD_TESTS)
  # The package built, installed (unpacked under a temporary prefix) and used: scripts/test-package.sh.
  combmap_add_script_test(package COMMAND ${PROJECT_SOURCE_DIR}/scripts/test-package.sh ${PROJECT_BINARY_DIR} LABELS slow)
endif()
