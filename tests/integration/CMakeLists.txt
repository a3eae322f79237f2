# The installed package must be usable by a consumer with find_package and
# with pkg-config, from a prefix that is not the build tree.
if(NOT SMAMID_SANITIZE) # the consumer is built without the sanitizer runtime
add_test(NAME install_consumer
    COMMAND ${CMAKE_COMMAND}
        -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
        -DBUILD_DIR=${PROJECT_BINARY_DIR}
        -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer
        -DGENERATOR=${CMAKE_GENERATOR}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
set_tests_properties(install_consumer PROPERTIES LABELS "install" TIMEOUT 300)
# the same with the library shared, as the packages build it (one target)
add_test(NAME install_consumer_shared
    COMMAND ${CMAKE_COMMAND}
        -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
        -DSHARED=ON
        -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer_shared
        -DGENERATOR=${CMAKE_GENERATOR}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
set_tests_properties(install_consumer_shared PROPERTIES LABELS "install" TIMEOUT 300)
endif()

# The simulated unit on a real pseudo-terminal line, read with libmodbus and mbpoll.
if(TARGET smamid-unit-sim)
    pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET libmodbus)
    add_executable(test_unit_sim test_unit_sim.c)
    target_link_libraries(test_unit_sim PRIVATE smamid::smamid PkgConfig::CMOCKA
                          PkgConfig::LIBMODBUS m)
    target_compile_definitions(test_unit_sim PRIVATE
        SMAMID_UNIT_SIM="$<TARGET_FILE:smamid-unit-sim>")
    add_test(NAME unit_sim COMMAND test_unit_sim)
    set_tests_properties(unit_sim PROPERTIES LABELS "integration" TIMEOUT 300)
endif()

