# combmap::imaging — image helpers several parts share: the square cell crop that the dataset export
# writes and the classifier and the descriptor net read (include/combmap/imaging/).
file(GLOB combmap_imaging_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(combmap_imaging SHARED ${combmap_imaging_sources})
add_library(combmap::imaging ALIAS combmap_imaging)
target_include_directories(combmap_imaging PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_imaging PUBLIC opencv_core Eigen3::Eigen PRIVATE opencv_imgproc)

if(COMBMAP_BUILD_TESTS)
  combmap_add_library_tests(combmap::imaging PREFIX imaging LINK opencv_imgproc)
endif()
