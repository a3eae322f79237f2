# Install the built library into a temporary prefix, then build and run a
# consumer against it twice: with find_package, and with pkg-config.
file(REMOVE_RECURSE ${WORK_DIR})
set(PREFIX ${WORK_DIR}/prefix)

function(run)
    execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
    endif()
    message(STATUS "${out}")
endfunction()

run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${PREFIX})

run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/integration/consumer -B ${WORK_DIR}/cmake -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${PREFIX})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/cmake)
run(${WORK_DIR}/cmake/consumer)

# pkg-config: the .pc file is relocatable, so the moved prefix must work too.
file(RENAME ${PREFIX} ${WORK_DIR}/moved)
file(GLOB_RECURSE pcfile ${WORK_DIR}/moved/*/smamid.pc)
get_filename_component(pcdir ${pcfile} DIRECTORY)
set(ENV{PKG_CONFIG_PATH} ${pcdir})
execute_process(COMMAND pkg-config --cflags --libs smamid OUTPUT_VARIABLE flags
                RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pkg-config does not know smamid")
endif()
separate_arguments(flags UNIX_COMMAND "${flags}")
run(cc -std=c99 -o ${WORK_DIR}/consumer_pc ${SOURCE_DIR}/tests/integration/consumer/consumer.c ${flags})
run(${WORK_DIR}/consumer_pc)
