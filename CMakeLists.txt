cmake_minimum_required(VERSION 3.25)
project(combmap VERSION 0.1.0 DESCRIPTION "Semantic maps of honeybee combs from gantry scans" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(COMBMAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(COMBMAP_BUILD_TESTS "Build the doctest suites" ON)
option(COMBMAP_BUILD_BENCH "Build the benchmark programs" ON)

# Designated initializers that leave fields at their defaults are intended (StageInfo).
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)
if(COMBMAP_SANITIZE)
  # vptr is off: oneTBB's flow graph casts freshly allocated task memory to the task type before
  # constructing it there (_flow_graph_impl.h), which the vptr check reports in TBB's own headers.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# One level under the prefix (not Debian's multiarch lib/<triplet>): plugins and models are found
# relative to the framework library (framework/include/combmap/install_paths.hpp).
set(CMAKE_INSTALL_LIBDIR lib CACHE PATH "libraries, one level under the prefix")
include(GNUInstallDirs)

set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# Where every plugin .so lands; the framework searches it first. The same place relative to the
# libraries as installed (framework/include/combmap/install_paths.hpp).
set(COMBMAP_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/lib/combmap/plugins)
# Test-only plugins (some deliberately broken), one directory each, never on the default path.
set(COMBMAP_TEST_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/test-plugins)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs dnn features2d calib3d videoio)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(TBB REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(SQLite3 REQUIRED)  # the map's open export (libsqlite3-dev)
find_package(JPEG REQUIRED)
if(COMBMAP_BUILD_TESTS)
  find_package(doctest REQUIRED)
  enable_testing()
endif()

# ccache, when installed, makes rebuilds in several build trees cheap (it changes no flags).
find_program(COMBMAP_CCACHE ccache)
if(COMBMAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${COMBMAP_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(CombmapTesting)
include(CombmapPlugin)
include(CombmapRos)

add_subdirectory(framework)
add_subdirectory(eval)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()
# Image and cell registration (docs/method.md §4.2-4.3): a library the register_* plugins and the map use.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/registration/CMakeLists.txt)
  add_subdirectory(registration)
endif()
# The temporal Bayes filter (docs/filter.md): a library the map and filter_bayes plugins and apps/ use.
add_subdirectory(filter)
# What `combmap review` reads and writes in a run folder (docs/review.md): the viewer plugin, the map
# and the CLI use it.
add_subdirectory(review)
# Windowed detection at a model's working scale: a library the learned detectors share.
add_subdirectory(detection)
# The square cell crop the dataset export writes and the classifier and descriptor net read.
add_subdirectory(imaging)
# The cell content classifier without a pipeline: the classify plugin and `combmap eval classification`.
add_subdirectory(classifier)
# Pictures of a map: the viewer plugin's sinks and `combmap render`.
add_subdirectory(viewer)
# The folder recording's manifest: the gantry plugin's recorders and source, and the map benchmark.
add_subdirectory(recording)
file(GLOB combmap_plugin_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/plugins/*)
# A build may take only some plugins (folder names); empty means every plugin in plugins/.
set(COMBMAP_PLUGINS "" CACHE STRING "plugins to build, ;-separated folder names (empty: all)")
# apps/ links libraries only, never a plugin: any subset of plugins configures and builds.
foreach(dir IN LISTS combmap_plugin_dirs)
  get_filename_component(plugin_name ${dir} NAME)
  if(COMBMAP_PLUGINS AND NOT plugin_name IN_LIST COMBMAP_PLUGINS)
    continue()
  endif()
  if(EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
add_subdirectory(apps)
if(COMBMAP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(COMBMAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
include(CombmapInstall)
