# Install the built library into a temporary prefix, then build and run a
# consumer against it twice: with find_package, and with pkg-config.
# With SHARED=ON the library is first built here as a distribution's package
# builds it (BUILD_SHARED_LIBS=ON, the library alone): both consumers must
# then run on libsmamid.so.1, which exports the public names only.
file(REMOVE_RECURSE ${WORK_DIR})
set(PREFIX ${WORK_DIR}/prefix)

function(run)
    execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
    endif()
    message(STATUS "${out}")
    set(run_out "${out}" PARENT_SCOPE)
endfunction()

# The consumer runs on the shared library of the prefix, not any other one.
function(uses_shared exe)
    if(SHARED)
        run(ldd ${exe})
        if(NOT run_out MATCHES "libsmamid\\.so\\.1 => ${WORK_DIR}/")
            message(FATAL_ERROR "${exe} does not run on the prefix's libsmamid.so.1:\n${run_out}")
        endif()
    endif()
endfunction()

if(SHARED)
    set(BUILD_DIR ${WORK_DIR}/build)
    run(${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${BUILD_DIR} -G ${GENERATOR} -DBUILD_SHARED_LIBS=ON
        -DSMAMID_BUILD_GATEWAY=OFF -DSMAMID_BUILD_TOOLS=OFF -DSMAMID_BUILD_SIM=OFF
        -DSMAMID_BUILD_CENTRE=OFF -DSMAMID_BUILD_EXAMPLES=OFF -DSMAMID_BUILD_TESTS=OFF
        -DSMAMID_BUILD_BENCH=OFF -DSMAMID_WERROR=ON)
    run(${CMAKE_COMMAND} --build ${BUILD_DIR})
    file(GLOB so ${BUILD_DIR}/libsmamid/libsmamid.so.1)
    run(nm -D --defined-only ${so})
    string(REGEX MATCHALL " T smamid_[a-z0-9_]+" public "${run_out}")
    list(LENGTH public npublic)
    if(run_out MATCHES " smamid__" OR npublic LESS 20)
        message(FATAL_ERROR "libsmamid.so.1 exports ${npublic} public names, or an internal one:\n${run_out}")
    endif()
    message(STATUS "libsmamid.so.1 exports ${npublic} public functions, no smamid__ name")
endif()

run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${PREFIX})

run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/integration/consumer -B ${WORK_DIR}/cmake -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${PREFIX})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/cmake)
run(${WORK_DIR}/cmake/consumer)
uses_shared(${WORK_DIR}/cmake/consumer)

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
if(SHARED)
    # a program linked with -lsmamid from a prefix off the loader's path
    file(GLOB_RECURSE solib ${WORK_DIR}/moved/*/libsmamid.so.1)
    get_filename_component(sodir ${solib} DIRECTORY)
    set(ENV{LD_LIBRARY_PATH} ${sodir})
endif()
run(${WORK_DIR}/consumer_pc)
uses_shared(${WORK_DIR}/consumer_pc)
