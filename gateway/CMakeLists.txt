find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)

# Everything but main, so the tests and the fuzzers can link the same code.
add_library(smamid_gw STATIC
    gw_action.c gw_alarm.c gw_average.c gw_command.c gw_config.c gw_json.c gw_mqtt.c gw_pending.c
    gw_pipeline.c gw_poll.c gw_result.c
    gw_store.c gw_wake.c)
target_include_directories(smamid_gw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smamid_gw PUBLIC smamid_host smamid_host_mqtt PkgConfig::CJSON
    PkgConfig::SQLITE Threads::Threads
    PRIVATE $<BUILD_INTERFACE:smamid_warnings>)

add_executable(smamid-gateway smamid_gateway.c)
target_link_libraries(smamid-gateway PRIVATE smamid_gw $<BUILD_INTERFACE:smamid_warnings>)

# a daemon, started by systemd, its man page in section 8: /usr/sbin
install(TARGETS smamid-gateway RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid-gateway.8
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
# its configuration file's format (generated from docs/gateway.md)
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/gateway.ini.5
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man5)
# What a site needs besides the program: the service (its sandbox is
# ctest systemd_unit's), a commented configuration to start from (a
# conffile in the Debian package), the schemas of what it publishes.
install(FILES smamid-gateway.service DESTINATION ${SMAMID_SYSTEMD_UNIT_DIR})
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/gateway.ini
        DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/smamid)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/schemas/
        DESTINATION ${CMAKE_INSTALL_DATADIR}/smamid/schemas FILES_MATCHING PATTERN "*.json")
