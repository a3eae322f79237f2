# The field tool: the command is `smamid` (the target name is the library's).
# It needs the host library and nothing of the gateway: no MQTT, no SQLite.
add_executable(smamid-tool smamid_tool.c tool_analyze.c tool_calibrate.c tool_read.c
    tool_field.c tool_record.c tool_scan.c tool_series.c tool_still.c)
set_target_properties(smamid-tool PROPERTIES OUTPUT_NAME smamid)
target_link_libraries(smamid-tool PRIVATE smamid_host $<BUILD_INTERFACE:smamid_warnings>)

install(TARGETS smamid-tool RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
