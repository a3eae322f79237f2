# Live tilts from a broker on a terminal: paho (loaded at start, host_mqtt.h)
# and cJSON only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
add_executable(smamid-watch smamid_watch.c)
target_link_libraries(smamid-watch PRIVATE smamid_host_mqtt PkgConfig::CJSON
    $<BUILD_INTERFACE:smamid_warnings>)

install(TARGETS smamid-watch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid-watch.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
