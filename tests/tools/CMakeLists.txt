# Test tools: programs that stand in for hardware.

# An XY table on a pseudo-terminal, speaking the table's protocol (shares the plugin's codec).
add_executable(combmap_xy_table_emulator xy_table_emulator.cpp ${PROJECT_SOURCE_DIR}/plugins/gantry/xy_table_protocol.cpp)
target_include_directories(combmap_xy_table_emulator PRIVATE ${PROJECT_SOURCE_DIR}/plugins/gantry)
target_link_libraries(combmap_xy_table_emulator PRIVATE fmt::fmt)

# gantry.live's tests spawn the emulator: build it first and tell them where it is.
if(TARGET combmap_test_plugin_gantry)
  add_dependencies(combmap_test_plugin_gantry combmap_xy_table_emulator)
  target_compile_definitions(combmap_test_plugin_gantry PRIVATE
    COMBMAP_XY_TABLE_EMULATOR="$<TARGET_FILE:combmap_xy_table_emulator>")
endif()
