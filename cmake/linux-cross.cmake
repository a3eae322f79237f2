# A Linux target other than the build machine's (a Raspberry Pi), with
# Debian's cross compiler and its multiarch -dev:ARCH libraries; included by
# cmake/aarch64-linux-gnu.cmake and cmake/arm-linux-gnueabihf.cmake, which set
# SMAMID_CROSS_TRIPLE (a file per target: CMake reads a toolchain file again
# for every try_compile, without the cache). Programs and tests run under
# qemu-user with the target's multiarch libraries.
string(REGEX MATCH "^[^-]+" SMAMID_CROSS_CPU "${SMAMID_CROSS_TRIPLE}")
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR ${SMAMID_CROSS_CPU})
set(CMAKE_C_COMPILER ${SMAMID_CROSS_TRIPLE}-gcc)
set(CMAKE_LIBRARY_ARCHITECTURE ${SMAMID_CROSS_TRIPLE})
# headers and libraries from the target's multiarch directories only
set(CMAKE_FIND_ROOT_PATH /usr/${SMAMID_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${SMAMID_CROSS_TRIPLE}/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
if(SMAMID_CROSS_CPU STREQUAL "arm")
    set(SMAMID_QEMU qemu-arm)
else()
    set(SMAMID_QEMU qemu-${SMAMID_CROSS_CPU})
endif()
# -L /: the target's multiarch libc6 (the one the -dev:ARCH packages pull in)
# with its own ld.so. The cross toolchain's /usr/TRIPLE holds another build
# of glibc whose ld.so, mixed with that libc.so.6, hangs in pthread_create
# (scripts/check-cross says more).
set(CMAKE_CROSSCOMPILING_EMULATOR ${SMAMID_QEMU} -L /)
