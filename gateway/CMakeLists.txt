find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
# paho's exported SSL target names OpenSSL::SSL without finding it: find it first.
find_package(OpenSSL REQUIRED)
find_package(eclipse-paho-mqtt-c REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)

# Everything but main, so the tests and the fuzzers can link the same code.
add_library(smamid_gw STATIC
    gw_action.c gw_alarm.c gw_command.c gw_config.c gw_json.c gw_mqtt.c gw_pipeline.c gw_poll.c gw_result.c
    gw_store.c)
target_include_directories(smamid_gw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smamid_gw PUBLIC smamid_host PkgConfig::CJSON PkgConfig::SQLITE
    eclipse-paho-mqtt-c::paho-mqtt3as Threads::Threads
    PRIVATE $<BUILD_INTERFACE:smamid_warnings>)

add_executable(smamid-gateway smamid_gateway.c)
target_link_libraries(smamid-gateway PRIVATE smamid_gw $<BUILD_INTERFACE:smamid_warnings>)
set_target_properties(smamid-gateway PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${SMAMID_BIN_DIR})

install(TARGETS smamid-gateway RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid-gateway.8
        DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
