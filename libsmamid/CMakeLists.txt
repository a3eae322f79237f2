configure_file(${PROJECT_SOURCE_DIR}/include/smamid/version.h.in
               ${PROJECT_BINARY_DIR}/include/smamid/version.h @ONLY)

add_library(smamid
    angle.c
    calib.c
    convert.c
    crc.c
    error.c
    internal.c
    regmap.c
    static.c
    quant.c
    noise.c
    stats.c
    tilt.c
    alarm.c)
if(SMAMID_HOST_FIT)
    target_sources(smamid PRIVATE multipos.c)
    target_compile_definitions(smamid PUBLIC SMAMID_HAVE_MULTIPOS=1)
    target_link_libraries(smamid PRIVATE m)
endif()
add_library(smamid::smamid ALIAS smamid)

target_include_directories(smamid PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(smamid PUBLIC c_std_99)
# SMAMID_SOVERSION is the ABI's: raised when a public struct or function
# changes incompatibly (the package is then libsmamid<N>); the project's
# 0.x version says nothing of the ABI.
set(SMAMID_SOVERSION 1)
set_target_properties(smamid PROPERTIES
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    VERSION ${SMAMID_SOVERSION}.${PROJECT_VERSION_MINOR}.${PROJECT_VERSION_PATCH}
    SOVERSION ${SMAMID_SOVERSION}
    EXPORT_NAME smamid)
# The warnings as this target's own flags, not a link to smamid_warnings: a
# static library's private links are exported (as an empty $<LINK_ONLY:>).
target_compile_options(smamid PRIVATE $<TARGET_PROPERTY:smamid_warnings,INTERFACE_COMPILE_OPTIONS>)
# ISO C99 as declared (the policy range of the top CMakeLists.txt makes
# C_EXTENSIONS OFF put -std=c99 on the line), and no fused multiply-adds:
# the double-precision fit must round the same on every target.
target_compile_options(smamid PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
# Shared (BUILD_SHARED_LIBS=ON, a distribution's package): the public
# smamid_* names only (libsmamid.map), never the internal smamid__*, and
# nothing left undefined.
get_target_property(smamid_kind smamid TYPE)
if(smamid_kind STREQUAL "SHARED_LIBRARY")
    set_target_properties(smamid PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/libsmamid.map)
    target_link_options(smamid PRIVATE
                        -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/libsmamid.map
                        -Wl,--no-undefined)
endif()

# --- install: headers, library, CMake package, pkg-config -------------------
include(CMakePackageConfigHelpers)
install(TARGETS smamid EXPORT smamidTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/smamid
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
    FILES_MATCHING PATTERN "*.h")
install(FILES ${PROJECT_BINARY_DIR}/include/smamid/version.h
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/smamid)
install(EXPORT smamidTargets
    NAMESPACE smamid::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/smamid)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/smamidConfig.cmake.in
    ${PROJECT_BINARY_DIR}/smamidConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/smamid)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/smamidConfigVersion.cmake
    COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/smamidConfig.cmake
              ${PROJECT_BINARY_DIR}/smamidConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/smamid)

if(SMAMID_HOST_FIT)
    set(SMAMID_PC_CFLAGS "-DSMAMID_HAVE_MULTIPOS=1")
    set(SMAMID_PC_LIBS_PRIVATE "-lm")
endif()
# pkg-config's prefix is relative to the .pc file, so an installed tree can move.
file(RELATIVE_PATH SMAMID_PC_PREFIX_REL "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
configure_file(${PROJECT_SOURCE_DIR}/cmake/smamid.pc.in ${PROJECT_BINARY_DIR}/smamid.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/smamid.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
