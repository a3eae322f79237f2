# Raspberry Pi 3/4/5 with a 64-bit OS (CMakePresets.json: aarch64)
set(SMAMID_CROSS_TRIPLE aarch64-linux-gnu)
include(${CMAKE_CURRENT_LIST_DIR}/linux-cross.cmake)
