add_executable(smamid-bench smamid_bench.c m0plus/kernels.c)
target_include_directories(smamid-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smamid-bench PRIVATE smamid::smamid m $<BUILD_INTERFACE:smamid_warnings>)

# The Cortex-M0+ instruction counter (scripts/bench): unicorn, where it is
# installed (scripts/check installs libunicorn-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(UNICORN IMPORTED_TARGET unicorn)
if(UNICORN_FOUND)
    add_executable(smamid-m0count m0count.c m0plus/kernels.c)
    target_include_directories(smamid-m0count PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(smamid-m0count PRIVATE smamid::smamid PkgConfig::UNICORN m
                          $<BUILD_INTERFACE:smamid_warnings>)
endif()
