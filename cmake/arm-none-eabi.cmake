# Bare-metal ARM toolchain (Debian's gcc-arm-none-eabi + libnewlib-arm-none-eabi).
# SMAMID_ARM_CPU selects the core (cortex-m0plus, cortex-m4, ...); SMAMID_ARM_FPU
# an optional hardware FPU (hard-float ABI when set).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
# There is no OS to run a test executable on, so CMake's compiler checks must
# link a static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_AR arm-none-eabi-ar)
set(CMAKE_RANLIB arm-none-eabi-ranlib)
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "size tool")

if(NOT SMAMID_ARM_CPU)
    set(SMAMID_ARM_CPU cortex-m0plus)
endif()
set(SMAMID_ARM_CPU "${SMAMID_ARM_CPU}" CACHE STRING "ARM core")
set(SMAMID_ARM_FPU "${SMAMID_ARM_FPU}" CACHE STRING "ARM FPU (empty: soft)")

set(_smamid_arm_flags "-mcpu=${SMAMID_ARM_CPU} -mthumb -ffunction-sections -fdata-sections")
if(SMAMID_ARM_FPU)
    string(APPEND _smamid_arm_flags " -mfpu=${SMAMID_ARM_FPU} -mfloat-abi=hard")
else()
    string(APPEND _smamid_arm_flags " -mfloat-abi=soft")
endif()
set(CMAKE_C_FLAGS_INIT "${_smamid_arm_flags}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections --specs=nano.specs --specs=nosys.specs")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
