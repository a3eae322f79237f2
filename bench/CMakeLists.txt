add_executable(smamid-bench smamid_bench.c m0plus/kernels.c)
target_include_directories(smamid-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smamid-bench PRIVATE smamid::smamid m $<BUILD_INTERFACE:smamid_warnings>)

# The Cortex-M0+ instruction counter (scripts/bench): unicorn, where it is
# installed (scripts/check installs libunicorn-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(UNICORN IMPORTED_TARGET unicorn)
if(UNICORN_FOUND)
    add_executable(smamid-m0count m0count.c m0plus/kernels.c)
    target_include_directories(smamid-m0count PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(smamid-m0count PRIVATE smamid::smamid PkgConfig::UNICORN m
                          $<BUILD_INTERFACE:smamid_warnings>)
endif()

# The gateway's floor (scripts/bench-gateway): its Modbus exchanges alone and
# its QoS 1 publishing alone, through the same port code and the same client.
if(SMAMID_BUILD_GATEWAY)
    add_executable(smamid-gateway-floor gateway_floor.c)
    pkg_check_modules(FLOOR_CJSON REQUIRED IMPORTED_TARGET libcjson)
    pkg_check_modules(FLOOR_SQLITE REQUIRED IMPORTED_TARGET sqlite3)
    target_link_libraries(smamid-gateway-floor PRIVATE smamid_host_mqtt PkgConfig::FLOOR_CJSON
                          PkgConfig::FLOOR_SQLITE
                          $<BUILD_INTERFACE:smamid_warnings>)
    set_target_properties(smamid-gateway-floor PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                          ${PROJECT_BINARY_DIR}/bin)
endif()

# The open field (scripts/bench-field): the unit firmware's windows, the
# gateway's pipeline and alarms, over simulated unit-years.
if(SMAMID_BUILD_GATEWAY AND TARGET smamid_unit_firmware)
    add_executable(smamid-bench-field field.c)
    target_link_libraries(smamid-bench-field PRIVATE smamid_gw smamid_unit_firmware m
                          $<BUILD_INTERFACE:smamid_warnings>)
    set_target_properties(smamid-bench-field PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                          ${PROJECT_BINARY_DIR}/bin)
endif()
