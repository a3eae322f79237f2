# The smallest firmware that converts, calibrates and computes one tilt: its
# linked size is what a unit's flash pays for libsmamid (plus libgcc's
# integer helpers it pulls in). No C runtime: a vector table and main only.
add_executable(m0plus_min_firmware min_firmware.c)
target_link_libraries(m0plus_min_firmware PRIVATE smamid::smamid gcc)
target_link_options(m0plus_min_firmware PRIVATE
    -nostartfiles -nostdlib -T${CMAKE_CURRENT_SOURCE_DIR}/min_firmware.ld
    -Wl,--gc-sections -Wl,-Map=${CMAKE_CURRENT_BINARY_DIR}/m0plus_min_firmware.map)
set_target_properties(m0plus_min_firmware PROPERTIES SUFFIX ".elf")
