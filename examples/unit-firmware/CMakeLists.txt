# The unit firmware's logic on libsmamid: C99, integers, no I/O. Built for the
# host (the simulated unit runs it) and for the Cortex-M0+ and M4F presets,
# where scripts/check-firmware checks it needs nothing a bare-metal part
# without an FPU must not pay for.
add_library(smamid_unit_firmware STATIC firmware.c)
target_include_directories(smamid_unit_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smamid_unit_firmware PUBLIC smamid::smamid
                      PRIVATE $<BUILD_INTERFACE:smamid_warnings>)
set_target_properties(smamid_unit_firmware PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
