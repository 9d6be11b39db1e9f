combmap_add_plugin(describe_cells
  SOURCES cell_descriptor_net.cpp xresnet_describer.cpp plugin.cpp
  LIBRARIES combmap::imaging opencv_dnn opencv_imgproc
  TESTS describe_cells_test.cpp
  TEST_LIBRARIES combmap::sim)

# One iteration of the descriptor training on a tiny export (training/descriptor/smoke_test.py);
# skipped, with a message, where Debian's python3 lacks torch.
if(COMBMAP_BUILD_TESTS)
  combmap_add_script_test(training.descriptor LABELS training slow
    COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/training/descriptor/smoke_test.py --combmap $<TARGET_FILE:combmap>)
endif()
