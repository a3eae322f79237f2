# Raspberry Pi with a 32-bit OS (CMakePresets.json: armhf)
set(SMAMID_CROSS_TRIPLE arm-linux-gnueabihf)
include(${CMAKE_CURRENT_LIST_DIR}/linux-cross.cmake)
