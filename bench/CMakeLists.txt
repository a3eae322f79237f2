add_executable(smamid-bench smamid_bench.c)
target_link_libraries(smamid-bench PRIVATE smamid::smamid m $<BUILD_INTERFACE:smamid_warnings>)
