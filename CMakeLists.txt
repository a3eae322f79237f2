cmake_minimum_required(VERSION 3.20...3.28)
project(smamid VERSION 0.2.0 DESCRIPTION "MEMS accelerometer inclinometer library" LANGUAGES C)

# GNUInstallDirs must come before any target so install paths are known.
include(GNUInstallDirs)

option(SMAMID_BUILD_TESTS "Build the cmocka tests" ON)
option(SMAMID_BUILD_BENCH "Build the benchmark programs" ON)
option(SMAMID_BUILD_EXAMPLES "Build the example programs" ON)
# One switch per program family (as Mosquitto's WITH_*): each builds its
# programs and what they share (host/) and needs only its own libraries.
option(SMAMID_BUILD_GATEWAY "Build smamid-gateway (needs libmodbus, paho-mqtt-c, SQLite, inih, cJSON)" ON)
option(SMAMID_BUILD_TOOLS "Build the field tools smamid and smamid-watch (need libmodbus, inih; smamid-watch also paho-mqtt-c, cJSON)" ON)
option(SMAMID_BUILD_SIM "Build smamid-unit-sim, the simulated unit the demo and the end-to-end tests run against (needs libmodbus, inih)" ON)
# The multi-position fit uses double; bare-metal builds leave it out so the
# library never needs soft-float helpers on a part without an FPU.
option(SMAMID_HOST_FIT "Build the host-only multi-position fit (needs double)" ON)
option(SMAMID_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SMAMID_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang)" OFF)
option(SMAMID_WERROR "Treat warnings as errors" OFF)
# BUILD_SHARED_LIBS=ON (CMake's own switch; a distribution's package) makes
# the library libsmamid.so.1, the programs linking it; OFF, libsmamid.a.
# The centre's ingest needs PostgreSQL's libpq: a monitoring centre's
# machine, not a Raspberry Pi's build
if(CMAKE_CROSSCOMPILING)
    set(SMAMID_CENTRE_DEFAULT OFF)
else()
    set(SMAMID_CENTRE_DEFAULT ON)
endif()
option(SMAMID_BUILD_CENTRE "Build smamid-centre, the monitoring centre's ingest (needs libpq)"
       ${SMAMID_CENTRE_DEFAULT})
# the daemons' (gateway, centre) systemd units
set(SMAMID_SYSTEMD_UNIT_DIR lib/systemd/system CACHE STRING
    "Where the systemd units go (relative to the prefix, or absolute: /lib/systemd/system)")
# Limits that size the library's public structs (written into smamid/version.h)
set(SMAMID_ALARM_MAX_LEVELS 4 CACHE STRING "Alarm levels per quantity (1..15)")
set(SMAMID_SERIES_MAX_POINTS 4096 CACHE STRING "Points of the longest alarm series (3..65535)")

# A bare-metal part builds the library alone. A Linux target (a Raspberry Pi:
# aarch64-linux-gnu, arm-linux-gnueabihf, with Debian's multiarch libraries)
# builds what it is asked to: its tests run under CMAKE_CROSSCOMPILING_EMULATOR
# (qemu-user).
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_NAME STREQUAL "Generic")
    set(SMAMID_BUILD_TESTS OFF CACHE BOOL "" FORCE)
    set(SMAMID_BUILD_BENCH OFF CACHE BOOL "" FORCE)
    set(SMAMID_BUILD_EXAMPLES OFF CACHE BOOL "" FORCE)
    set(SMAMID_BUILD_GATEWAY OFF CACHE BOOL "" FORCE)
    set(SMAMID_BUILD_TOOLS OFF CACHE BOOL "" FORCE)
    set(SMAMID_BUILD_SIM OFF CACHE BOOL "" FORCE)
    set(SMAMID_BUILD_CENTRE OFF CACHE BOOL "" FORCE)
endif()
if(CMAKE_CROSSCOMPILING AND SMAMID_CROSS_TRIPLE AND SMAMID_BUILD_GATEWAY)
    include(cmake/cross-libraries.cmake)
endif()

# Warnings live in an INTERFACE target linked privately, so consumers of the
# installed library never inherit our flags.
add_library(smamid_warnings INTERFACE)
target_compile_options(smamid_warnings INTERFACE
    -Wall -Wextra -Wshadow -Wconversion -Wno-sign-conversion
    -Wstrict-prototypes -Wmissing-prototypes
    $<$<BOOL:${SMAMID_WERROR}>:-Werror>)

if(SMAMID_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                        -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
endif()

if(SMAMID_FUZZ)
    # the code under test carries the fuzzer's coverage and the sanitizers
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                        -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(libsmamid)

# The Linux programs: what they share (host/), the daemon (gateway/), the
# field tools (tools/) and the simulated unit (tools/smamid-unit-sim) that the
# end-to-end tests and the demo drive. Each program's folder includes only
# host/ and the library; host/ includes only the library.
# Every program lands in one folder of the build tree, whichever folder of the
# source holds it: BUILD/bin/smamid-gateway, BUILD/bin/smamid, ... (the tests
# and benchmarks below keep theirs beside their sources' build folders).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
if(SMAMID_BUILD_GATEWAY OR SMAMID_BUILD_TOOLS OR SMAMID_BUILD_SIM OR SMAMID_BUILD_CENTRE)
    add_subdirectory(host)
endif()
if(SMAMID_BUILD_GATEWAY)
    add_subdirectory(gateway)
endif()
if(SMAMID_BUILD_TOOLS)
    add_subdirectory(tools)
endif()
if(SMAMID_BUILD_CENTRE)
    add_subdirectory(centre)
endif()
# The unit firmware: for the simulated unit and the open-field benchmark, and
# cross-built for the parts.
if(SMAMID_BUILD_SIM OR SMAMID_BUILD_GATEWAY OR SMAMID_BUILD_EXAMPLES OR
   (CMAKE_CROSSCOMPILING AND SMAMID_ARM_CPU))
    add_subdirectory(examples/unit-firmware)
endif()
if(SMAMID_BUILD_SIM)
    add_subdirectory(tools/smamid-unit-sim)
endif()
if(SMAMID_BUILD_EXAMPLES)
    add_subdirectory(examples)
endif()
unset(CMAKE_RUNTIME_OUTPUT_DIRECTORY)
if(SMAMID_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
if(SMAMID_BUILD_BENCH)
    add_subdirectory(bench)
endif()
if(CMAKE_CROSSCOMPILING AND SMAMID_ARM_CPU STREQUAL "cortex-m0plus")
    add_subdirectory(bench/firmware)
    add_subdirectory(bench/m0plus)
endif()
if(SMAMID_FUZZ)
    add_subdirectory(tests/fuzz)
endif()
