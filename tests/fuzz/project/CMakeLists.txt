# The fuzz targets, built by clang++ (see ../CMakeLists.txt). The readers under test are compiled
# here from the project's sources with coverage instrumentation, so libFuzzer sees their branches.
cmake_minimum_required(VERSION 3.25)
project(combmap_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(TBB REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(JPEG REQUIRED)

set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
file(GLOB framework_sources ${COMBMAP_SOURCE_DIR}/framework/src/*.cpp)
add_library(fuzzed_code STATIC ${framework_sources} ${COMBMAP_SOURCE_DIR}/recording/src/manifest.cpp)
target_include_directories(fuzzed_code PUBLIC ${COMBMAP_SOURCE_DIR}/framework/include ${COMBMAP_SOURCE_DIR}/recording/include)
target_compile_options(fuzzed_code PUBLIC ${sanitize} PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(fuzzed_code PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp fmt::fmt
  Boost::headers Boost::filesystem TBB::tbb nlohmann_json::nlohmann_json ZLIB::ZLIB JPEG::JPEG ${CMAKE_DL_LIBS})

foreach(t pipeline_yaml manifest_csv map_file)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE fuzzed_code)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer ${sanitize})
endforeach()
