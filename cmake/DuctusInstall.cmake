# Installing ductus (issue 23): `cmake --install build --prefix P` and the Debian packages (CPack).
# Component "runtime" (package ductus): the binary, its data, man pages, completions, udev rules.
# Component "development" (package libductus-dev): the static libraries, public headers and the
# CMake package (find_package(ductus CONFIG)) with targets ductus::planner, ::motion,
# ::firmware_link, ::drivers, ::sim. The tool's own rules are in tools/CMakeLists.txt.
include(CMakePackageConfigHelpers)

# Data the binary reads at run time (tools/ductus/data_dir.cpp finds it relative to bin/).
# The machine presets are compiled in; their JSON here is for reading and copying.
install(DIRECTORY ${DUCTUS_SOURCE_DATA_DIR}/examples ${DUCTUS_SOURCE_DATA_DIR}/machines ${DUCTUS_SOURCE_DATA_DIR}/reference
  DESTINATION ${CMAKE_INSTALL_DATADIR}/ductus COMPONENT runtime)
# udev reads /usr/lib/udev/rules.d (and /etc/udev/rules.d), not LIBDIR's multiarch folder.
install(FILES ${PROJECT_SOURCE_DIR}/packaging/udev/70-ductus.rules DESTINATION lib/udev/rules.d COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/install.md ${PROJECT_SOURCE_DIR}/docs/formats.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)

# The CMake package. ductus_options travels along as ductus::options: the static libraries link it
# privately, so consumers get its link options (the sanitizers in a DUCTUS_SANITIZE build) and
# nothing else.
set_target_properties(ductus_options PROPERTIES EXPORT_NAME options)
install(TARGETS ductus_options EXPORT ductusTargets COMPONENT development)
set(DUCTUS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ductus)
install(EXPORT ductusTargets NAMESPACE ductus:: DESTINATION ${DUCTUS_CMAKE_DIR} COMPONENT development)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/ductusConfig.cmake.in ${PROJECT_BINARY_DIR}/ductusConfig.cmake
  INSTALL_DESTINATION ${DUCTUS_CMAKE_DIR})
# 0.x: a minor version may change the API, so only the same minor version is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/ductusConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/ductusConfig.cmake ${PROJECT_BINARY_DIR}/ductusConfigVersion.cmake
  DESTINATION ${DUCTUS_CMAKE_DIR} COMPONENT development)

# Debian packages: cpack -G DEB in the build folder, or `cmake --build build --target deb`.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ductus)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "ductus maintainers <ductus@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "pen-plotter controller with human-like (Sigma-Lognormal) motion")
set(CPACK_PACKAGE_DESCRIPTION "ductus plans drawings with the Sigma-Lognormal model of handwriting movement and
streams them to pen plotters (AxiDraw/EiBotBoard, GRBL, Marlin) and drawing arms, with simulators
for dry runs, a tablet recorder and a local studio page.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime development)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION utils)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME ductus)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)  # Depends from the linked shared libraries (dpkg-shlibdeps)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "hershey-fonts-data")
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_NAME libductus-dev)
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_SECTION libdevel)
# The static libraries' own dependencies, which the CMake package finds (cmake/ductusConfig.cmake.in).
set(CPACK_DEBIAN_DEVELOPMENT_PACKAGE_DEPENDS
  "libeigen3-dev, nlohmann-json3-dev, libpugixml-dev, libserialport-dev, libusb-1.0-0-dev, libevdev-dev, pkg-config")
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION}")
set(CPACK_COMPONENT_DEVELOPMENT_DESCRIPTION "ductus's libraries for C++ programs: planner, motion, firmware_link, drivers and sim
as static libraries with headers and a CMake package (find_package(ductus CONFIG)).")
include(CPack)
add_custom_target(deb COMMAND ${CMAKE_CPACK_COMMAND} -G DEB --config ${PROJECT_BINARY_DIR}/CPackConfig.cmake -B ${PROJECT_BINARY_DIR}/packages
  WORKING_DIRECTORY ${PROJECT_BINARY_DIR} COMMENT "Building the Debian packages into ${PROJECT_BINARY_DIR}/packages" VERBATIM)
add_dependencies(deb ductus ductus_docs)
