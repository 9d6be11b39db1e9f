add_executable(combmap
  main.cpp
  cli_common.cpp
  commands/run_commands.cpp
  commands/inspect_command.cpp
  commands/filter_commands.cpp
  commands/eval_commands.cpp
  commands/detect_command.cpp
  commands/recording_commands.cpp
  commands/dataset_commands.cpp
  commands/dataset_real_command.cpp
  commands/render_command.cpp
  commands/eval_registration_command.cpp
  commands/eval_classification_command.cpp
  commands/eval_real_command.cpp
  commands/eval_calibration_command.cpp
  commands/map_commands.cpp
  commands/map_sqlite.cpp
  commands/register_command.cpp
  commands/batch_command.cpp
  batch/side_table.cpp
  batch/side_job.cpp
  batch/local_runner.cpp
  batch/slurm_job.cpp
  batch/batch_summary.cpp)
target_include_directories(combmap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(combmap PRIVATE combmap::framework combmap::filter combmap::eval combmap::sim CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_imgproc opencv_imgcodecs)
target_link_libraries(combmap PRIVATE combmap::registration)  # eval registration, register
target_link_libraries(combmap PRIVATE combmap::classifier)  # eval classification
target_link_libraries(combmap PRIVATE combmap::viewer)  # render
target_link_libraries(combmap PRIVATE SQLite::SQLite3 yaml-cpp)  # map export --format sqlite (docs/map-data.md)
target_compile_definitions(combmap PRIVATE COMBMAP_VERSION="${PROJECT_VERSION}")
combmap_depends_on_plugins(combmap)

# `combmap review` and `combmap dataset from-review` (docs/review.md), in a library of their own so
# that the HTTP library's flags stay out of the other commands. The page's files are compiled in:
# the binary serves them offline with nothing installed beside it.
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/review_web_files.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/review_web_files.cpp
          -DBASE=${CMAKE_SOURCE_DIR}/review/web -DFILES=index.html,app.js,style.css
          -P ${CMAKE_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${CMAKE_SOURCE_DIR}/review/web/index.html ${CMAKE_SOURCE_DIR}/review/web/app.js
          ${CMAKE_SOURCE_DIR}/review/web/style.css ${CMAKE_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the review page"
  VERBATIM)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_library(combmap_review_commands STATIC commands/review_command.cpp review/run_folder.cpp review/review_server.cpp
            review/review_dataset.cpp ${CMAKE_CURRENT_BINARY_DIR}/review_web_files.cpp)
target_include_directories(combmap_review_commands PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/review)
target_link_libraries(combmap_review_commands PRIVATE combmap::framework combmap::review combmap::filter CLI11::CLI11
  PkgConfig::HTTPLIB yaml-cpp fmt::fmt nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
target_link_libraries(combmap PRIVATE combmap_review_commands)
