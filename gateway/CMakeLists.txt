find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
# paho's exported SSL target names OpenSSL::SSL without finding it: find it first.
find_package(OpenSSL REQUIRED)
find_package(eclipse-paho-mqtt-c REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)

# Everything but main, so the field tool and the tests can link the same code.
add_library(smamid_gw STATIC
    gw_action.c gw_alarm.c gw_calfile.c gw_command.c gw_config.c gw_log.c gw_modbus.c gw_mqtt.c
    gw_poll.c gw_result.c gw_store.c)
target_include_directories(smamid_gw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# 64-bit file sizes and times on 32-bit Linux too (armhf: the store passes
# 2 GB, and a 32-bit time_t ends in 2038). PUBLIC: every file that shares a
# struct with time_t or off_t in it must agree. No-ops on 64-bit hosts;
# gw_log.c refuses to build if they did not take.
target_compile_definitions(smamid_gw PUBLIC _FILE_OFFSET_BITS=64 _TIME_BITS=64)
target_link_libraries(smamid_gw PUBLIC smamid::smamid PkgConfig::LIBMODBUS smamid_ini
    PkgConfig::CJSON PkgConfig::SQLITE eclipse-paho-mqtt-c::paho-mqtt3as Threads::Threads m
    PRIVATE $<BUILD_INTERFACE:smamid_warnings>)

add_executable(smamid-gateway smamid_gateway.c)
target_link_libraries(smamid-gateway PRIVATE smamid_gw $<BUILD_INTERFACE:smamid_warnings>)

# the field tool: the command is `smamid` (the target name is the library's)
add_executable(smamid-tool smamid_tool.c tool_analyze.c tool_bus.c tool_calibrate.c tool_series.c
    tool_still.c)
set_target_properties(smamid-tool PROPERTIES OUTPUT_NAME smamid)
target_link_libraries(smamid-tool PRIVATE smamid_gw $<BUILD_INTERFACE:smamid_warnings>)

add_executable(smamid-watch smamid_watch.c)
target_link_libraries(smamid-watch PRIVATE smamid_gw $<BUILD_INTERFACE:smamid_warnings>)

install(TARGETS smamid-tool smamid-gateway smamid-watch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid-gateway.8
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
