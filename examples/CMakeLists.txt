add_executable(smamid-variometric-demo variometric_demo.c)
target_link_libraries(smamid-variometric-demo PRIVATE smamid::smamid m
                      $<BUILD_INTERFACE:smamid_warnings>)

# The simulated unit needs libmodbus and inih (Debian ships only .pc files).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
add_executable(smamid-unit-sim unit-sim/main.c unit-sim/scenario.c unit-sim/unit.c)
target_link_libraries(smamid-unit-sim PRIVATE smamid::smamid PkgConfig::LIBMODBUS PkgConfig::INIH
                      m $<BUILD_INTERFACE:smamid_warnings>)
