# The gateway end to end: Mosquitto, socat, the simulated units, the gateway and
# mosquitto_sub, orchestrated by Python (Debian's /usr/bin/python3, stdlib only).
# the whole system: the gateway, the simulated units and the field tools
if(TARGET smamid-gateway AND TARGET smamid-unit-sim AND TARGET smamid-tool AND
   TARGET smamid-watch)
    foreach(case BadConfigs Operation Idle Baseline Polling Raw Links Paper Durability Faults
                 Implausible Hostile SlowDrip FullDisk Restarts DeclaredNoise Notify
                 OtherUnit)
        add_test(NAME gateway_${case}
            COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_gateway_e2e.py
                    ${PROJECT_BINARY_DIR} ${case})
        set_tests_properties(gateway_${case} PROPERTIES LABELS "e2e" TIMEOUT 400)
    endforeach()
    # FullDisk mounts a tmpfs: where that is not allowed it says so and is
    # reported skipped, not passed
    set_tests_properties(gateway_FullDisk PROPERTIES SKIP_RETURN_CODE 77)
    # These two hold the gateway to a pace (a share of each unit's windows a
    # second, a backlog outrun before the store's minute): beside another e2e
    # simulation on two cores a starved gateway misses windows whatever the
    # hostile units do. In this stop's CI runs each failed once that way
    # (Hostile: 90 of 95 windows against a bound of 90.25, on the host build
    # and under the sanitizers; FullDisk under the sanitizers, mended in the
    # store itself in 33e8854). They run alone, so that they measure the
    # gateway and not the machine's other test.
    set_tests_properties(gateway_Hostile gateway_FullDisk PROPERTIES RUN_SERIAL TRUE)
    foreach(case Scan Scan19200 DeadUnit MapVersion SixPosition MultiPosition Thermal Analyze
                 Consumer Files CalibrateField Readme)
        add_test(NAME tool_${case}
            COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_tool_e2e.py
                    ${PROJECT_BINARY_DIR} ${case})
        set_tests_properties(tool_${case} PROPERTIES LABELS "e2e" TIMEOUT 300)
    endforeach()
    # real sensors' data: the shared Xsens recording and synthetic real-part noise
    foreach(case Xsens Synthetic)
        add_test(NAME real_${case}
            COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_real_sensors.py
                    ${PROJECT_BINARY_DIR} ${case})
        set_tests_properties(real_${case} PROPERTIES LABELS "e2e" TIMEOUT 300)
    endforeach()
    if(TARGET smamid-centre)
        foreach(case Chaos Restart Journal Rejects Gaps Config Export Tls Noise DeadGateway Incarnations
                Forged Report Places Months)
            add_test(NAME centre_${case}
                COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_centre_e2e.py
                        ${PROJECT_BINARY_DIR} ${case})
            set_tests_properties(centre_${case} PROPERTIES LABELS "e2e" TIMEOUT 400)
        endforeach()
    endif()
    foreach(case Creep Forecast Outage Quality OpenField)
        add_test(NAME alarms_${case}
            COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_alarms_e2e.py
                    ${PROJECT_BINARY_DIR} ${case})
        set_tests_properties(alarms_${case} PROPERTIES LABELS "e2e" TIMEOUT 400)
    endforeach()
    # a simulated week at 6000 times real time: 100 s; 2000 times (300 s) where a
    # sanitizer slows the sim and the gateway
    set_tests_properties(alarms_OpenField PROPERTIES TIMEOUT 800)
    if(SMAMID_SANITIZE)
        set_tests_properties(alarms_OpenField PROPERTIES ENVIRONMENT SMAMID_SANITIZED=1)
    endif()
endif()
