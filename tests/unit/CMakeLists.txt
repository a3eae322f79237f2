# A check of the machine's tools rather than of our code (systemd-analyze,
# groff, a cross compiler, python3-jsonschema): labelled "env", apart from
# "unit", so that `ctest -L unit` (scripts/check quick) needs only the build.
# Configure never fails for one: without PROGRAM, NAME is a test that fails
# saying which program is missing and which package gives it, and
# NAME_present is false (the caller adds its real test when it is true: a
# command holding ';' cannot pass through a function's arguments whole).
function(smamid_env_tool name program package)
    find_program(SMAMID_ENV_${name} ${program})
    if(SMAMID_ENV_${name})
        set(${name}_present TRUE PARENT_SCOPE)
    else()
        set(${name}_present FALSE PARENT_SCOPE)
        add_test(NAME ${name} COMMAND sh -c
            "echo '${name}: ${program} not found: apt-get install ${package}' >&2; exit 1")
        set_tests_properties(${name} PROPERTIES LABELS "env" TIMEOUT 60)
    endif()
endfunction()

# A C test of a programs' library (smamid_host, smamid_gw), with any of a
# program's own sources it needs
function(smamid_lib_test name lib)
    add_executable(test_${name} test_${name}.c ${ARGN})
    target_link_libraries(test_${name} PRIVATE ${lib} PkgConfig::CMOCKA m
                          $<BUILD_INTERFACE:smamid_warnings>)
    add_test(NAME ${name} COMMAND test_${name})
    set_tests_properties(${name} PROPERTIES LABELS "unit" TIMEOUT 60)
endfunction()

function(smamid_test name)
    add_executable(test_${name} test_${name}.c)
    target_link_libraries(test_${name} PRIVATE smamid::smamid PkgConfig::CMOCKA m
                          $<BUILD_INTERFACE:smamid_warnings>)
    # Tests call internal helpers' effects only through the public API, but
    # they may use long double references and assert-free release builds.
    target_compile_definitions(test_${name} PRIVATE
        SMAMID_SHARED_DATA_DIR="${SMAMID_SHARED_DATA_DIR}")
    add_test(NAME ${name} COMMAND test_${name})
    set_tests_properties(${name} PROPERTIES LABELS "unit" TIMEOUT 300)
endfunction()

foreach(t alarm angle calib convert crc error noise quant regmap static stats tilt)
    smamid_test(${t})
endforeach()
# the noise's Monte Carlo is millions of samples: about 17 s here, 4 minutes
# under qemu-user (a Raspberry Pi's build, scripts/check-cross); the σ's at
# every place in a code (quant) about 7 s here
if(CMAKE_CROSSCOMPILING_EMULATOR)
    set_tests_properties(noise quant PROPERTIES TIMEOUT 900)
endif()
if(SMAMID_HOST_FIT)
    smamid_test(multipos)
endif()

# The build-time limits (smamid/version.h) can be set by a firmware build that
# compiles the sources itself: the alarm tests again, against the library's
# own sources built with 6 levels and 8192-point series.
file(GLOB SMAMID_LIB_SOURCES ${PROJECT_SOURCE_DIR}/libsmamid/*.c)
list(FILTER SMAMID_LIB_SOURCES EXCLUDE REGEX "multipos\\.c$")
add_executable(test_alarm_limits test_alarm.c ${SMAMID_LIB_SOURCES})
target_include_directories(test_alarm_limits PRIVATE ${PROJECT_SOURCE_DIR}/include
                           ${PROJECT_BINARY_DIR}/include)
target_compile_definitions(test_alarm_limits PRIVATE SMAMID_ALARM_MAX_LEVELS=6
                           SMAMID_SERIES_MAX_POINTS=8192u)
target_link_libraries(test_alarm_limits PRIVATE PkgConfig::CMOCKA m
                      $<BUILD_INTERFACE:smamid_warnings>)
add_test(NAME alarm_limits COMMAND test_alarm_limits)
set_tests_properties(alarm_limits PROPERTIES LABELS "unit" TIMEOUT 300)

# angle.c's quotient and root kernels (static) at their stated bounds: the
# test compiles angle.c itself, with the helpers it needs.
add_executable(test_angle_kernels test_angle_kernels.c ${PROJECT_SOURCE_DIR}/libsmamid/internal.c)
target_include_directories(test_angle_kernels PRIVATE ${PROJECT_SOURCE_DIR}/libsmamid
                           ${PROJECT_SOURCE_DIR}/include ${PROJECT_BINARY_DIR}/include)
target_link_libraries(test_angle_kernels PRIVATE PkgConfig::CMOCKA m
                      $<BUILD_INTERFACE:smamid_warnings>)
add_test(NAME angle_kernels COMMAND test_angle_kernels)
set_tests_properties(angle_kernels PROPERTIES LABELS "unit" TIMEOUT 300)

# The integer library's results hashed (the M0+ counter's exact kernels,
# bench/m0plus/kernels.c): scripts/check-cross compares the host's lines with
# arm64's and armhf's under qemu. Under the sanitizers a test of its own:
# every kernel on every input, undefined behaviour fails it.
add_executable(test_kernels_golden kernels_golden.c ${PROJECT_SOURCE_DIR}/bench/m0plus/kernels.c)
target_include_directories(test_kernels_golden PRIVATE ${PROJECT_SOURCE_DIR}/bench)
target_link_libraries(test_kernels_golden PRIVATE smamid::smamid m $<BUILD_INTERFACE:smamid_warnings>)
if(SMAMID_SANITIZE)
    add_test(NAME kernels_sanitized COMMAND test_kernels_golden)
    set_tests_properties(kernels_sanitized PROPERTIES LABELS "unit" TIMEOUT 300)
endif()

# The library's tables of the normal tail, the rounding bias and the 95 %
# factor are what their long-double source prints (scripts/gen-quant-tables,
# built with the build machine's compiler: it runs here, also in a cross build).
add_test(NAME quant_tables COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/gen-quant-tables --check cc)
set_tests_properties(quant_tables PROPERTIES LABELS "unit" TIMEOUT 120)
# the atan pieces of libsmamid/angle.c, the same way
add_test(NAME angle_tables COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/gen-angle-tables --check cc)
set_tests_properties(angle_tables PROPERTIES LABELS "unit" TIMEOUT 120)
# gateway.ini(5) is what docs/gateway.md's table of keys gives
add_test(NAME gateway_ini_man COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/gen-gateway-ini-man --check)
set_tests_properties(gateway_ini_man PROPERTIES LABELS "unit" TIMEOUT 60)

# Each JSON schema loads alone (a consumer's validator takes one file per
# topic): the copies each embeds of the others are exactly those files.
# (python3-jsonschema: an environment check, it says so when the module is missing)
add_test(NAME schemas_bundled COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_schemas.py)
set_tests_properties(schemas_bundled PROPERTIES LABELS "env" TIMEOUT 60)

# The layout's arrows (README, Layout): programs -> host/ -> the library, no
# header of another program's folder, no circle between a folder's modules.
add_test(NAME layout_include_graph
    COMMAND sh ${PROJECT_SOURCE_DIR}/scripts/include-graph ${PROJECT_BINARY_DIR})
set_tests_properties(layout_include_graph PROPERTIES LABELS "unit" TIMEOUT 60)

# The README's ten lines of firmware, taken from README.md itself: they compile
# with the project's warnings as errors, link against the library and run
file(READ ${PROJECT_SOURCE_DIR}/README.md readme)
string(FIND "${readme}" "Ten lines of firmware" at)
string(SUBSTRING "${readme}" ${at} -1 readme)
string(FIND "${readme}" "```c\n" at)
math(EXPR at "${at} + 5")
string(SUBSTRING "${readme}" ${at} -1 readme)
string(FIND "${readme}" "```" end)
string(SUBSTRING "${readme}" 0 ${end} readme)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/readme_firmware.c
    "/* generated from README.md by tests/unit/CMakeLists.txt */\n"
    "int pitch_of(const int32_t counts[3], const struct smamid_cal *cal, int32_t temp_mdegc,\n"
    "             int32_t *pitch_ugon);\n"
    "${readme}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md)
add_executable(test_readme_firmware readme_firmware_main.c
    ${CMAKE_CURRENT_BINARY_DIR}/readme_firmware.c)
# the prototype goes before the README's #include: pitch_of's types come from it
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/readme_firmware.c PROPERTIES
    COMPILE_OPTIONS "-include;smamid/smamid.h")
target_link_libraries(test_readme_firmware PRIVATE smamid::smamid smamid_warnings)
add_test(NAME readme_firmware COMMAND test_readme_firmware)
set_tests_properties(readme_firmware PROPERTIES LABELS "unit" TIMEOUT 60)

# A program built with another SMAMID_ALARM_MAX_LEVELS than the library's
# fails to link (smamid/alarm.h: the limit is in the link names): built by
# the test itself, with this build's compiler and flags, and the linker's
# complaint is what passes (a compile error would not name the symbol)
math(EXPR other_levels "${SMAMID_ALARM_MAX_LEVELS} % 15 + 1")
add_executable(abi_limits_mismatch EXCLUDE_FROM_ALL abi_limits.c)
target_compile_definitions(abi_limits_mismatch PRIVATE SMAMID_ALARM_MAX_LEVELS=${other_levels})
target_link_libraries(abi_limits_mismatch PRIVATE smamid::smamid)
add_test(NAME abi_limits COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR}
         --target abi_limits_mismatch)
set_tests_properties(abi_limits PROPERTIES LABELS "unit" TIMEOUT 120
    PASS_REGULAR_EXPRESSION "undefined reference to `smamid_alarm_init_l${other_levels}'")
# and with the library's own limit, the same program links and runs
add_executable(test_abi_limits abi_limits.c)
target_link_libraries(test_abi_limits PRIVATE smamid::smamid)
add_test(NAME abi_limits_match COMMAND test_abi_limits)
set_tests_properties(abi_limits_match PROPERTIES LABELS "unit" TIMEOUT 60)

if(TARGET smamid_unit_firmware)
# the unit firmware alone, as a vendor runs it
add_executable(test_unit_firmware test_unit_firmware.c)
target_link_libraries(test_unit_firmware PRIVATE smamid_unit_firmware PkgConfig::CMOCKA
                      $<BUILD_INTERFACE:smamid_warnings>)
add_test(NAME unit_firmware COMMAND test_unit_firmware)
set_tests_properties(unit_firmware PROPERTIES LABELS "unit" TIMEOUT 60)
endif()

if(SMAMID_BUILD_GATEWAY)
    add_executable(test_gw_store test_gw_store.c)
    target_link_libraries(test_gw_store PRIVATE smamid_gw PkgConfig::CMOCKA)
    add_test(NAME gw_store COMMAND test_gw_store)
    set_tests_properties(gw_store PROPERTIES LABELS "unit" TIMEOUT 120)
    add_executable(test_gw_pipeline test_gw_pipeline.c)
    target_link_libraries(test_gw_pipeline PRIVATE smamid_gw PkgConfig::CMOCKA m
                          $<BUILD_INTERFACE:smamid_warnings>)
    add_test(NAME gw_pipeline COMMAND test_gw_pipeline)
    set_tests_properties(gw_pipeline PROPERTIES LABELS "unit" TIMEOUT 120)
    smamid_lib_test(gw_config smamid_gw)
    smamid_lib_test(gw_window smamid_gw)
    smamid_lib_test(gw_average smamid_gw)
    smamid_lib_test(gw_command smamid_gw)
    smamid_lib_test(gw_blame smamid_gw)
    smamid_lib_test(gw_status smamid_gw)
    smamid_lib_test(gw_pending smamid_gw)
    smamid_lib_test(host_mqtt smamid_gw)
    smamid_lib_test(gw_alarm smamid_gw)
    smamid_lib_test(gw_json smamid_gw)
endif()
if(TARGET smamid_centre)
    smamid_lib_test(ct_ingest smamid_centre)
    smamid_lib_test(ct_journal smamid_centre)
endif()


if(SMAMID_BUILD_GATEWAY)
    # the service's sandbox: systemd-analyze's exposure at "OK" or better (under 5.0;
    # the threshold is in tenths); the unit is analysed offline, no systemd needed
    set(services "systemd_unit:gateway")
    if(SMAMID_BUILD_CENTRE)
        list(APPEND services "systemd_unit_centre:centre")
    endif()
    foreach(pair ${services})
        string(REPLACE ":" ";" pair "${pair}")
        list(GET pair 0 name)
        list(GET pair 1 program)
        smamid_env_tool(${name} systemd-analyze systemd)
        if(${name}_present)
            add_test(NAME ${name}
                COMMAND sh -c "out=$(systemd-analyze security --offline=true --threshold=49 \"$0\" 2>&1); rc=$?; echo \"$out\" | tail -1; exit $rc"
                        ${PROJECT_SOURCE_DIR}/${program}/smamid-${program}.service)
            set_tests_properties(${name} PROPERTIES LABELS "env" TIMEOUT 60)
        endif()
    endforeach()
    # 32-bit ARM (armhf): the gateway's own compile definitions give it a 64-bit
    # time_t and off_t (host_log.c does not build otherwise); compiled with the
    # cross compiler, as a Raspberry Pi build would be
    smamid_env_tool(armhf_64bit_time arm-linux-gnueabihf-gcc gcc-arm-linux-gnueabihf)
    if(armhf_64bit_time_present)
        add_test(NAME armhf_64bit_time
            COMMAND sh -c "$0 -std=c99 -Wall -Wextra -Werror -D$<JOIN:$<TARGET_PROPERTY:smamid_host,INTERFACE_COMPILE_DEFINITIONS>, -D> -I$1/host -I$1/include -c $1/host/host_log.c -o armhf-host_log.o"
                    ${SMAMID_ENV_armhf_64bit_time} ${PROJECT_SOURCE_DIR})
        set_tests_properties(armhf_64bit_time PROPERTIES LABELS "env" TIMEOUT 60)
    endif()
    # a Raspberry Pi's configure on a machine without the target's libraries
    # says every -dev:arm64 package missing and how to install them, not the
    # first pkg-config name alone (cmake/cross-libraries.cmake)
    smamid_env_tool(cross_libraries_named aarch64-linux-gnu-gcc gcc-aarch64-linux-gnu)
    if(cross_libraries_named_present)
        add_test(NAME cross_libraries_named
            COMMAND sh -c "rm -rf cross-libs && ! cmake -S $0 -B cross-libs -G Ninja --toolchain $0/cmake/aarch64-linux-gnu.cmake -DSMAMID_CROSS_PKGCONFIG_DIR=/nonexistent/pkgconfig > cross-libs.log 2>&1; r=$?; cat cross-libs.log; [ $r -eq 0 ] && grep -q 'apt-get install libinih-dev:arm64 libmodbus-dev:arm64 libcjson-dev:arm64 libsqlite3-dev:arm64 libcmocka-dev:arm64 libpaho-mqtt-dev:arm64 libssl-dev:arm64' cross-libs.log && grep -q 'dpkg --add-architecture arm64' cross-libs.log"
                    ${PROJECT_SOURCE_DIR})
        set_tests_properties(cross_libraries_named PROPERTIES LABELS "env" TIMEOUT 120)
    endif()
    # the man pages render without a single groff warning
    smamid_env_tool(man_pages groff groff-base)
    if(man_pages_present)
        add_test(NAME man_pages
            COMMAND sh -c "out=$(groff -man -Tutf8 -ww -z \"$@\" 2>&1); echo \"$out\"; test -z \"$out\"" sh
                    ${PROJECT_SOURCE_DIR}/docs/man/smamid.1 ${PROJECT_SOURCE_DIR}/docs/man/smamid-gateway.8
                    ${PROJECT_SOURCE_DIR}/docs/man/smamid-watch.1
                    ${PROJECT_SOURCE_DIR}/docs/man/smamid-centre.8
                    ${PROJECT_SOURCE_DIR}/docs/man/smamid-unit-sim.1
                    ${PROJECT_SOURCE_DIR}/docs/man/gateway.ini.5)
        set_tests_properties(man_pages PROPERTIES LABELS "env" TIMEOUT 60)
    endif()
endif()

# what every Linux program shares (host/)
if(TARGET smamid_host)
    # the in-place thermal fit on series with known truths
    smamid_lib_test(host_thermal smamid_host)
    # the field tool's recording reader (its own source: the tool is a program)
    smamid_lib_test(tool_series smamid_host ${PROJECT_SOURCE_DIR}/tools/smamid/tool_series.c)
    target_include_directories(test_tool_series PRIVATE ${PROJECT_SOURCE_DIR}/tools/smamid)
    smamid_lib_test(host_calfile smamid_host)
    smamid_lib_test(host_ini smamid_host)
    smamid_lib_test(host_opt smamid_host)
    smamid_lib_test(host_rtu smamid_host)
    # the port's reading of replies, on a real pseudo-terminal
    find_package(Threads REQUIRED)
    add_executable(test_host_modbus test_host_modbus.c)
    target_link_libraries(test_host_modbus PRIVATE smamid_host PkgConfig::CMOCKA Threads::Threads
                          $<BUILD_INTERFACE:smamid_warnings>)
    add_test(NAME host_modbus COMMAND test_host_modbus)
    set_tests_properties(host_modbus PROPERTIES LABELS "unit" TIMEOUT 60)
endif()
