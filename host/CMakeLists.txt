# What every Linux program here shares: the line-numbered INI reader, the
# option tables (getopt_long and --help from one table), the
# serial port and Modbus I/O, calibration files, clocks, logging and the
# uncertainty of a window, a broker's TLS and credential keys. No MQTT
# client, SQLite or JSON: the field tool and the simulated unit link this and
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

