# The simulated unit is a Linux program: the unit firmware (examples/unit-firmware/) on
# simulated physics and faults; the host library gives it the line-numbered
# scenario reader, the clock and libmodbus.
add_executable(smamid-unit-sim main.c scenario.c unit.c)
target_link_libraries(smamid-unit-sim PRIVATE smamid_unit_firmware smamid_host
                      $<BUILD_INTERFACE:smamid_warnings>)
install(TARGETS smamid-unit-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid-unit-sim.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
