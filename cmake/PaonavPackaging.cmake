# Debian packages with CPack (`tools/dev package`): one package per install
# component of deploy/CMakeLists.txt. Build with -DCMAKE_INSTALL_PREFIX=/usr so
# the units' ExecStart (configured from the install dirs) is /usr/...
#   paonav-host     paonavd, paonav, paonav-scenario, paonav-validate, unit, config
#   paonav-tracker  paonav-tracker, unit, config, udev rules
#   paonav-marker   paonav-marker, unit, config, udev rules, i2c-dev loading
# Depends come from dpkg-shlibdeps (the libraries the binaries link) plus
# what the maintainer scripts call.
set(paonav_components)
if(PAONAV_BUILD_HOST)
  list(APPEND paonav_components host)
endif()
if(PAONAV_BUILD_TRACKER)
  list(APPEND paonav_components tracker)
endif()
if(PAONAV_BUILD_MARKER)
  list(APPEND paonav_components marker)
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_COMPONENTS_ALL ${paonav_components})
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_GROUPING IGNORE)
set(CPACK_PACKAGE_NAME paonav)
set(CPACK_PACKAGE_VENDOR "paonav")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_PACKAGE_DIRECTORY ${PROJECT_BINARY_DIR}/packages)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "paonav maintainers <maintainers@users.noreply.paonav.example>")
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://github.com/paonav/paonav")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
endif()
# Every package's maintainer scripts run systemd-sysusers (systemd) and
# deb-systemd-helper (init-system-helpers, essential: no Depends needed).
set(paonav_script_depends "systemd")

set(CPACK_COMPONENT_HOST_DESCRIPTION "paonav host: navigation daemon, CLI and tools
 paonavd fuses the tracking unit's camera frames and the marker board's
 IMU samples into the acetabular fragment's orientation for peri-acetabular
 osteotomy, and publishes it to the paonav CLI. Includes the systemd unit,
 the default configuration in /etc/paonav and a chrony server configuration
 for the boards.")
set(CPACK_COMPONENT_TRACKER_DESCRIPTION "paonav tracking unit: camera frame streamer
 paonav-tracker captures frames with libcamera on the tracking unit and
 streams them over ZeroMQ to paonavd. Includes the systemd unit, the default
 configuration in /etc/paonav and udev rules for the camera devices.")
set(CPACK_COMPONENT_MARKER_DESCRIPTION "paonav marker board: BNO055 IMU streamer
 paonav-marker polls the augmented marker's BNO055 over I2C at 100 Hz and
 streams orientation samples over ZeroMQ to paonavd. Includes the systemd
 unit, the default configuration in /etc/paonav, i2c-dev loading and udev
 rules for the I2C bus and GPIO chip.")

# paonav_package(COMP PKG UNIT SYSUSERS CONFFILES [UDEV trigger-args] [MODULES])
function(paonav_package comp pkg unit conffiles udev_trigger modules_load)
  string(TOUPPER ${comp} C)
  set(PKG ${pkg})
  set(UNIT ${unit})
  set(SYSUSERS ${pkg}.conf)
  set(UDEV_RULES "")
  set(UDEV_TRIGGER "")
  if(udev_trigger)
    set(UDEV_RULES yes)
    set(UDEV_TRIGGER "${udev_trigger}")
  endif()
  set(MODULES_LOAD "${modules_load}")
  set(dir ${PROJECT_BINARY_DIR}/deploy/debian/${pkg})
  foreach(script postinst prerm postrm)
    configure_file(${PROJECT_SOURCE_DIR}/deploy/debian/${script}.in ${dir}/${script} @ONLY
                   FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endforeach()
  string(REPLACE ";" "\n" conffiles_text "${conffiles}")
  file(WRITE ${dir}/conffiles "${conffiles_text}\n")
  set(CPACK_DEBIAN_${C}_PACKAGE_NAME ${pkg} PARENT_SCOPE)
  set(CPACK_DEBIAN_${C}_FILE_NAME DEB-DEFAULT PARENT_SCOPE)
  set(CPACK_DEBIAN_${C}_PACKAGE_DEPENDS "${paonav_script_depends}" PARENT_SCOPE)
  set(CPACK_DEBIAN_${C}_PACKAGE_CONTROL_EXTRA "${dir}/postinst;${dir}/prerm;${dir}/postrm;${dir}/conffiles" PARENT_SCOPE)
endfunction()

set(etc ${CMAKE_INSTALL_FULL_SYSCONFDIR})
if(PAONAV_BUILD_HOST)
  paonav_package(host paonav-host paonavd.service "${etc}/paonav/paonavd.toml;${etc}/chrony/conf.d/paonav-host.conf" "" "")
  set(CPACK_DEBIAN_HOST_PACKAGE_RECOMMENDS chrony)
endif()
if(PAONAV_BUILD_TRACKER)
  paonav_package(tracker paonav-tracker paonav-tracker.service "${etc}/paonav/tracker.toml"
                 "--subsystem-match=video4linux --subsystem-match=media --subsystem-match=dma_heap" "")
  set(CPACK_DEBIAN_TRACKER_PACKAGE_RECOMMENDS chrony)
  if(CMAKE_CROSSCOMPILING)
    # The board's libcamera is Raspberry Pi OS's package, not a dpkg-installed
    # library here (tools/dev cross-builds the same ABI from source), so
    # dpkg-shlibdeps cannot name it: the dependency is written by name, and
    # dpkg-shlibdeps is shown where the library is (it skips libraries whose
    # package it cannot tell, CPack runs it with --ignore-missing-info).
    set(CPACK_DEBIAN_TRACKER_PACKAGE_DEPENDS "${CPACK_DEBIAN_TRACKER_PACKAGE_DEPENDS}, ${PAONAV_LIBCAMERA_PACKAGE}")
    set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS "${PAONAV_LIBCAMERA_LIBDIR}")
  endif()
endif()
if(PAONAV_BUILD_MARKER)
  paonav_package(marker paonav-marker paonav-marker.service "${etc}/paonav/marker.toml"
                 "--subsystem-match=i2c-dev --subsystem-match=gpio" yes)
  set(CPACK_DEBIAN_MARKER_PACKAGE_RECOMMENDS "chrony, i2c-tools")
endif()

include(CPack)
