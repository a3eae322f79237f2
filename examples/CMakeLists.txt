add_executable(smamid-variometric-demo variometric_demo.c)
target_link_libraries(smamid-variometric-demo PRIVATE smamid::smamid m
                      $<BUILD_INTERFACE:smamid_warnings>)

# The simulated unit needs libmodbus (Debian ships only a .pc file) and the
# shared config reader, smamid_ini.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
add_executable(smamid-unit-sim unit-sim/main.c unit-sim/scenario.c unit-sim/unit.c)
target_link_libraries(smamid-unit-sim PRIVATE smamid::smamid PkgConfig::LIBMODBUS smamid_ini
                      m $<BUILD_INTERFACE:smamid_warnings>)
