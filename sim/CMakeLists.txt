ductus_module(sim PUBLIC_DEPS ductus::firmware_link ductus::motion)

# ductus-avr-harness: the arm firmware under simavr with its UART on a pty (sim/avr_harness), when
# Debian's libsimavr-dev is installed.
pkg_check_modules(SIMAVR IMPORTED_TARGET simavr)
if(SIMAVR_FOUND)
  # framing.c decodes the firmware's executed reports for the pulse log.
  add_executable(ductus-avr-harness avr_harness/main.cpp ${PROJECT_SOURCE_DIR}/firmware_link/src/framing.c)
  target_include_directories(ductus-avr-harness PRIVATE ${PROJECT_SOURCE_DIR}/firmware_link/include)
  target_link_libraries(ductus-avr-harness PRIVATE ductus_options PkgConfig::SIMAVR)
else()
  message(STATUS "libsimavr-dev not found: ductus-avr-harness is not built")
endif()
