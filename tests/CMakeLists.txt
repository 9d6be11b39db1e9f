add_subdirectory(plugins)
add_subdirectory(tools)

add_executable(combmap_test_framework
  framework/main_test.cpp
  framework/options_test.cpp
  framework/validation_test.cpp
  framework/plugin_loading_test.cpp
  framework/plugin_abi_test.cpp
  framework/runtime_test.cpp
  framework/cli_test.cpp
  framework/eval_real_cli_test.cpp
  framework/map_io_test.cpp
  framework/resume_test.cpp
  framework/shipped_pipelines_test.cpp
  framework/batch_test.cpp
  framework/coco_cli_test.cpp
  framework/map_export_test.cpp
  framework/nms_test.cpp)
target_link_libraries(combmap_test_framework PRIVATE combmap::testkit fmt::fmt opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json)
target_compile_definitions(combmap_test_framework PRIVATE
  COMBMAP_FIXTURE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
  COMBMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  COMBMAP_CLI="$<TARGET_FILE:combmap>")
add_dependencies(combmap_test_framework combmap)
combmap_depends_on_plugins(combmap_test_framework)
combmap_discover_tests(combmap_test_framework PREFIX framework ENVIRONMENT "COMBMAP_PLUGIN_PATH=")

# libFuzzer targets for the pipeline YAML, the manifest CSV and the .cmap reader (tests/fuzz), run
# for a bounded time each; built with Debian's clang++ when it and libFuzzer are there.
option(COMBMAP_FUZZ "build the libFuzzer targets (clang++) and run each for COMBMAP_FUZZ_SECONDS in the suite" ON)
if(COMBMAP_FUZZ)
  add_subdirectory(fuzz)
endif()

# The docs a clone reads resolve inside the clone (links, repository paths, method citations).
add_executable(combmap_test_docs docs/doc_links_test.cpp)
target_link_libraries(combmap_test_docs PRIVATE doctest::doctest)
target_compile_definitions(combmap_test_docs PRIVATE COMBMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
combmap_discover_tests(combmap_test_docs PREFIX docs.links)

# .ci/run's skip check (scripts/check-no-skips.py) on ctest JUnit reports (tests/fixtures/junit):
# one with a case skipped by COMBMAP_SKIP and one by exit 77 must fail naming both; one without passes.
combmap_add_script_test(ci.check_no_skips LABELS unit
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_no_skips_test.sh ${CMAKE_SOURCE_DIR}/scripts/check-no-skips.py
          ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/junit)

# A build of one plugin configures: the CLI links libraries, never a plugin (issue 17 point 1).
combmap_add_script_test(cmake.one_plugin LABELS unit TIMEOUT 300
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tools/one_plugin_configure_test.sh ${PROJECT_SOURCE_DIR} detect_cht)

# `combmap batch` on a real single-node Slurm started by the test (skipped, 77, without slurm-wlm).
combmap_add_script_test(batch.slurm LABELS slow TIMEOUT 900
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/batch/slurm_test.sh $<TARGET_FILE:combmap>
          ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/pipelines/resume_map.yaml)
set_tests_properties(batch.slurm PROPERTIES ENVIRONMENT "COMBMAP_PLUGIN_PATH=")

# The detectors' scale test (issue 15): needs the three detector plugins and the simulator.
if(TARGET combmap_plugin_detect_yolo AND TARGET combmap_plugin_detect_frcnn AND TARGET combmap_plugin_detect_cht)
  add_executable(combmap_test_detector_scale detectors/scale_test.cpp framework/main_test.cpp)
  target_link_libraries(combmap_test_detector_scale PRIVATE combmap::testkit combmap::sim fmt::fmt)
  combmap_depends_on_plugins(combmap_test_detector_scale)
  combmap_discover_tests(combmap_test_detector_scale PREFIX detectors.scale LABELS slow ENVIRONMENT "COMBMAP_PLUGIN_PATH=")
  # The shipped detectors scored by eval.detection on a held-out world (issue 19).
  add_executable(combmap_test_detector_heldout detectors/heldout_test.cpp framework/main_test.cpp)
  target_link_libraries(combmap_test_detector_heldout PRIVATE combmap::testkit combmap::sim)
  combmap_depends_on_plugins(combmap_test_detector_heldout)
  combmap_discover_tests(combmap_test_detector_heldout PREFIX detectors.heldout LABELS slow ENVIRONMENT "COMBMAP_PLUGIN_PATH=")
endif()
