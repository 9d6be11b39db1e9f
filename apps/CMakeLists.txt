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
  commands/render_command.cpp
  commands/eval_registration_command.cpp
  commands/eval_classification_command.cpp
  commands/map_commands.cpp
  commands/register_command.cpp)
target_include_directories(combmap PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(combmap PRIVATE combmap::framework combmap::filter combmap::eval combmap::sim CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_imgproc opencv_imgcodecs)
target_link_libraries(combmap PRIVATE combmap::registration)  # eval registration, register
target_link_libraries(combmap PRIVATE combmap_classify_objects)  # eval classification
target_link_libraries(combmap PRIVATE combmap::viewer)  # render
target_compile_definitions(combmap PRIVATE COMBMAP_VERSION="${PROJECT_VERSION}")
combmap_depends_on_plugins(combmap)
