# Test-only plugins, each in its own directory so a test picks exactly the one it means.
foreach(p testing bad_abi bad_layout no_descriptor duplicate_stage)
  set(src ${p}.cpp)
  if(p STREQUAL "testing")
    set(src testing_stages.cpp)
  endif()
  combmap_add_plugin(${p} SOURCES ${src} OUTPUT_DIR ${COMBMAP_TEST_PLUGIN_OUTPUT_DIR}/${p})
endforeach()
