find_package(PkgConfig REQUIRED)
# Debian's cmocka ships a config file that defines no target: use its .pc.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

# Real recordings made outside the project live beside the repository.
get_filename_component(SMAMID_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

# Three kinds, one folder each: unit/ (a module alone, in C with cmocka, or a
# file's own check), integration/ (a program or the installed package on a
# real line or prefix), e2e/ (the whole system: Mosquitto, socat, the units,
# the gateway, the field tool). ctest -L unit|integration|install|e2e.
add_subdirectory(unit)
add_subdirectory(integration)
add_subdirectory(e2e)
