# libFuzzer harnesses (clang, fuzzer + ASan + UBSan): preset "fuzz", run by
# scripts/fuzz (scripts/check runs each briefly). Seeds: corpus/NAME/.
set(SMAMID_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)

function(smamid_fuzz name)
    add_executable(fuzz_${name} fuzz_${name}.c ${ARGN})
    target_compile_options(fuzz_${name} PRIVATE ${SMAMID_FUZZ_FLAGS})
    target_link_options(fuzz_${name} PRIVATE ${SMAMID_FUZZ_FLAGS})
    target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endfunction()

smamid_fuzz(regmap)
target_link_libraries(fuzz_regmap PRIVATE smamid::smamid)

smamid_fuzz(config)
target_link_libraries(fuzz_config PRIVATE smamid_gw)
smamid_fuzz(calfile)
target_link_libraries(fuzz_calfile PRIVATE smamid_host)

smamid_fuzz(recording ${PROJECT_SOURCE_DIR}/tools/smamid/tool_series.c
            ${PROJECT_SOURCE_DIR}/tools/smamid/tool_still.c)
target_include_directories(fuzz_recording PRIVATE ${PROJECT_SOURCE_DIR}/tools/smamid)
target_link_libraries(fuzz_recording PRIVATE smamid_host)

smamid_fuzz(scenario ${PROJECT_SOURCE_DIR}/tools/smamid-unit-sim/scenario.c)
target_include_directories(fuzz_scenario PRIVATE ${PROJECT_SOURCE_DIR}/tools/smamid-unit-sim)
target_link_libraries(fuzz_scenario PRIVATE smamid_host)

smamid_fuzz(reply)
target_link_libraries(fuzz_reply PRIVATE smamid_gw)

smamid_fuzz(command)
target_link_libraries(fuzz_command PRIVATE smamid_gw)

smamid_fuzz(quant)
target_link_libraries(fuzz_quant PRIVATE smamid::smamid)
