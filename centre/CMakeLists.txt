# smamid-centre: a monitoring centre's ingest, MQTT (paho) into PostgreSQL
# (libpq). Its checks and its configuration are a library, for the tests.
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)

add_library(smamid_centre STATIC ct_config.c ct_db.c ct_export.c ct_ingest.c ct_journal.c
            ct_report.c)
target_include_directories(smamid_centre PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(smamid_centre PUBLIC smamid_host PkgConfig::CJSON PkgConfig::LIBPQ m
    PRIVATE $<BUILD_INTERFACE:smamid_warnings>)

add_executable(smamid-centre smamid_centre.c)
# the client loaded at start (host_mqtt.h): the TLS build for a TLS URI,
# as a centre's broker is often another machine's
target_link_libraries(smamid-centre PRIVATE smamid_centre smamid_host_mqtt
    Threads::Threads $<BUILD_INTERFACE:smamid_warnings>)

install(TARGETS smamid-centre RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/smamid-centre.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
install(FILES smamid-centre.service DESTINATION ${SMAMID_SYSTEMD_UNIT_DIR})
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/centre.ini DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/smamid)
# Grafana: the dashboard where the provisioning file (dashboards.yaml) looks,
# the provisioning files as examples (docs/centre.md, Grafana)
install(FILES grafana/smamid-site.json DESTINATION ${CMAKE_INSTALL_DATADIR}/smamid/grafana)
install(FILES grafana/datasource.yaml grafana/dashboards.yaml
    DESTINATION ${CMAKE_INSTALL_DATADIR}/smamid/grafana/provisioning)
