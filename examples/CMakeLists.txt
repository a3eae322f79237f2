# The variometric demo: the paper's analysis on the library alone.
add_executable(smamid-variometric-demo variometric_demo.c)
target_link_libraries(smamid-variometric-demo PRIVATE smamid::smamid m
                      $<BUILD_INTERFACE:smamid_warnings>)
