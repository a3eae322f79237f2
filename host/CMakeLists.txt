# What every Linux program here shares: the line-numbered INI reader, the
# option tables (getopt_long and --help from one table), the
# serial port and Modbus I/O, calibration files, clocks, logging and the
# uncertainty of a window, a broker's TLS and credential keys; and, a library
# of its own (smamid_host_mqtt, below), the one MQTT client adapter. No
# SQLite or JSON: the field tool and the simulated unit link smamid_host and
# the library only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)

add_library(smamid_host STATIC host_calfile.c host_clock.c host_ini.c host_log.c host_modbus.c
    host_field.c host_mqtt_auth.c host_notify.c host_opt.c host_rtu.c host_signal.c host_thermal.c
    host_window.c)
target_include_directories(smamid_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# 64-bit file sizes and times on 32-bit Linux too (armhf: the store passes
# 2 GB, and a 32-bit time_t ends in 2038). PUBLIC: every file that shares a
# struct with time_t or off_t in it must agree. No-ops on 64-bit hosts;
# host_log.c refuses to build if they did not take.
target_compile_definitions(smamid_host PUBLIC _FILE_OFFSET_BITS=64 _TIME_BITS=64)
target_link_libraries(smamid_host PUBLIC smamid::smamid PkgConfig::INIH PkgConfig::LIBMODBUS m
    PRIVATE $<BUILD_INTERFACE:smamid_warnings>)


# The one MQTT adapter (host_mqtt.c) of the programs that talk to a broker:
# apart, so the field tool and the simulated unit need no paho. Only paho's
# header: the client is loaded at start (the TLS build for a TLS URI), so
# both of its libraries must be installed (libpaho-mqtt1.3 has them).
if(SMAMID_BUILD_GATEWAY OR SMAMID_BUILD_CENTRE OR SMAMID_BUILD_TOOLS)
    # paho's exported SSL target names OpenSSL::SSL without finding it: find it first.
    find_package(OpenSSL REQUIRED)
    find_package(eclipse-paho-mqtt-c REQUIRED)
    find_library(SMAMID_PAHO_3A paho-mqtt3a REQUIRED)
    find_library(SMAMID_PAHO_3AS paho-mqtt3as REQUIRED)
    add_library(smamid_host_mqtt STATIC host_mqtt.c)
    # the header's folder, read here: the imported target is seen in this folder only
    get_target_property(SMAMID_PAHO_INCLUDE eclipse-paho-mqtt-c::paho-mqtt3a
                        INTERFACE_INCLUDE_DIRECTORIES)
    target_include_directories(smamid_host_mqtt PUBLIC ${SMAMID_PAHO_INCLUDE})
    find_package(Threads REQUIRED)
    target_link_libraries(smamid_host_mqtt PUBLIC smamid_host Threads::Threads ${CMAKE_DL_LIBS}
        PRIVATE $<BUILD_INTERFACE:smamid_warnings>)
endif()
