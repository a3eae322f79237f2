# A Raspberry Pi's build (cmake/linux-cross.cmake) links the target's
# multiarch -dev:ARCH libraries. Without them, the first pkg_check_modules
# fails on one name ("Package 'inih', required by 'virtual:world', not
# found"); this says every package missing at once, and the command that
# installs them (scripts/check-cross runs it).
set(SMAMID_CROSS_PKGCONFIG_DIR "/usr/lib/${SMAMID_CROSS_TRIPLE}/pkgconfig" CACHE PATH
    "Where the target's multiarch pkg-config files are")
if(SMAMID_CROSS_TRIPLE MATCHES "^aarch64")
    set(smamid_deb_arch arm64)
elseif(SMAMID_CROSS_TRIPLE MATCHES "^arm.*hf$")
    set(smamid_deb_arch armhf)
else()
    set(smamid_deb_arch "${SMAMID_CROSS_CPU}")
endif()
# pkg-config name, Debian package: what host/, gateway/ and tests/ find
set(smamid_cross_needs inih:libinih-dev libmodbus:libmodbus-dev libcjson:libcjson-dev
    sqlite3:libsqlite3-dev)
if(SMAMID_BUILD_TESTS)
    list(APPEND smamid_cross_needs cmocka:libcmocka-dev)
endif()
set(smamid_missing "")
foreach(need IN LISTS smamid_cross_needs)
    string(REPLACE ":" ";" need "${need}")
    list(GET need 0 pc)
    list(GET need 1 deb)
    if(NOT EXISTS "${SMAMID_CROSS_PKGCONFIG_DIR}/${pc}.pc")
        list(APPEND smamid_missing "${deb}:${smamid_deb_arch}")
    endif()
endforeach()
# paho's CMake package (the gateway finds it by find_package), and OpenSSL's
if(NOT EXISTS "${SMAMID_CROSS_PKGCONFIG_DIR}/../cmake/eclipse-paho-mqtt-c")
    list(APPEND smamid_missing "libpaho-mqtt-dev:${smamid_deb_arch}")
endif()
if(NOT EXISTS "${SMAMID_CROSS_PKGCONFIG_DIR}/openssl.pc")
    list(APPEND smamid_missing "libssl-dev:${smamid_deb_arch}")
endif()
if(smamid_missing)
    list(JOIN smamid_missing " " smamid_missing_words)
    message(FATAL_ERROR
        "The ${smamid_deb_arch} (${SMAMID_CROSS_TRIPLE}) libraries are missing from "
        "${SMAMID_CROSS_PKGCONFIG_DIR}: ${smamid_missing_words}\n"
        "Install them (as root), then configure again:\n"
        "  dpkg --add-architecture ${smamid_deb_arch} && apt-get update\n"
        "  apt-get install ${smamid_missing_words}\n"
        "(scripts/check-cross does both, for arm64 and armhf.)")
endif()
