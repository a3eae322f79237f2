# The kernels of scripts/bench's M0+ counts, with the library's sources
# compiled in at -O2 (the speed a firmware built for speed gets; the
# footprint figures stay those of the -Os library), and newlib's float libm
# for the float path beside them. The counter (bench/m0count.c, a host
# program on unicorn) runs it.
file(GLOB M0_LIB_SOURCES ${PROJECT_SOURCE_DIR}/libsmamid/*.c)
list(FILTER M0_LIB_SOURCES EXCLUDE REGEX "multipos\\.c$")
add_executable(m0plus_bench m0plus_bench.c kernels.c ${M0_LIB_SOURCES})
target_include_directories(m0plus_bench PRIVATE ${PROJECT_SOURCE_DIR}/include
                           ${PROJECT_BINARY_DIR}/include)
target_compile_options(m0plus_bench PRIVATE -O2)
target_link_libraries(m0plus_bench PRIVATE m c gcc)
target_link_options(m0plus_bench PRIVATE -nostartfiles -T${CMAKE_CURRENT_SOURCE_DIR}/m0plus_bench.ld)
set_target_properties(m0plus_bench PROPERTIES SUFFIX ".elf")
