# combmap::review — what `combmap review` (docs/review.md) reads and writes in a run folder:
# corrections (append-only JSON lines), scan tile pyramids and per-scan observation logs. The
# viewer.review sink writes pyramids and observations, map.update reads corrections, and the
# review server (apps/review) and `combmap dataset from-review` read all three.
add_library(combmap_review SHARED src/corrections.cpp src/scan_pyramid.cpp src/observation_log.cpp)
add_library(combmap::review ALIAS combmap_review)
target_include_directories(combmap_review PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(combmap_review PUBLIC combmap::framework opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs fmt::fmt nlohmann_json::nlohmann_json)

if(COMBMAP_BUILD_TESTS)
  file(GLOB combmap_review_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cpp)
  add_executable(combmap_test_review ${combmap_review_tests} ${CMAKE_SOURCE_DIR}/tests/framework/main_test.cpp)
  target_link_libraries(combmap_test_review PRIVATE combmap::review combmap::testkit doctest::doctest opencv_imgcodecs fmt::fmt)
  add_test(NAME review COMMAND combmap_test_review WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
endif()

# The page in a real browser (test/review_browser_test.py: Debian's headless Chromium over the
# DevTools protocol) and `combmap dataset from-review`, on a small run review.run makes first.
if(COMBMAP_BUILD_TESTS)
  find_program(COMBMAP_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  set(review_run_dir ${CMAKE_BINARY_DIR}/review_test_run)
  add_test(NAME review.run
    COMMAND ${CMAKE_COMMAND} -E env COMBMAP_PLUGIN_PATH= $<TARGET_FILE:combmap> run ${CMAKE_CURRENT_SOURCE_DIR}/test/review_test.yaml
            --out ${review_run_dir} --quiet)
  set_tests_properties(review.run PROPERTIES FIXTURES_SETUP review_run TIMEOUT 600 LABELS "review")
  add_test(NAME review.browser
    COMMAND ${COMBMAP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/review_browser_test.py --cli $<TARGET_FILE:combmap>
            --run ${review_run_dir} --screenshots ${CMAKE_BINARY_DIR}/review_screenshots)
  set_tests_properties(review.browser PROPERTIES FIXTURES_REQUIRED review_run SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "review;browser")
  set(review_corrected_dir ${CMAKE_BINARY_DIR}/review_test_corrected_run)
  add_test(NAME review.dataset
    COMMAND ${COMBMAP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/review_dataset_test.py --cli $<TARGET_FILE:combmap>
            --run ${review_run_dir} --keep-corrected-run ${review_corrected_dir})
  set_tests_properties(review.dataset PROPERTIES FIXTURES_REQUIRED review_run FIXTURES_SETUP review_corrected TIMEOUT 300
                       LABELS "review")
  # map.update's review_corrections through `combmap run`, resumed too (test/review_map_test.py).
  add_test(NAME review.map_corrections
    COMMAND ${COMBMAP_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test/review_map_test.py --cli $<TARGET_FILE:combmap>
            --run ${review_run_dir})
  set_tests_properties(review.map_corrections PROPERTIES FIXTURES_REQUIRED review_run TIMEOUT 600 LABELS "review")
  # The corrected run's from-review set fine-tunes the shipped classifier and YOLO (a few
  # iterations; training/review_finetune_test.py); skipped (77) without torch.
  add_test(NAME training.review_finetune
    COMMAND ${COMBMAP_PYTHON3} ${CMAKE_SOURCE_DIR}/training/review_finetune_test.py --cli $<TARGET_FILE:combmap>
            --corrected-run ${review_corrected_dir})
  set_tests_properties(training.review_finetune PROPERTIES FIXTURES_REQUIRED review_corrected SKIP_RETURN_CODE 77 TIMEOUT 300
                       LABELS "training")
endif()

if(COMBMAP_BUILD_BENCH)
  add_executable(combmap_bench_review bench_review.cpp)
  target_link_libraries(combmap_bench_review PRIVATE combmap::review opencv_imgproc fmt::fmt)
  target_compile_definitions(combmap_bench_review PRIVATE COMBMAP_REVIEW_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                             COMBMAP_CLI="$<TARGET_FILE:combmap>")
endif()
