# The ATmega328P arm firmware, cross-compiled with Debian's gcc-avr/avr-libc by a custom command (the
# project's toolchain is the host's). Custom commands stay out of compile_commands.json, so
# clang-tidy (scripts/tidy.sh) never sees these sources with host flags.
find_program(DUCTUS_AVR_GCC avr-gcc)
find_program(DUCTUS_AVR_SIZE avr-size)
if(NOT DUCTUS_AVR_GCC)
  message(STATUS "avr-gcc not found: the arm firmware (firmware/arm) is not built")
  return()
endif()
set(DUCTUS_ARM_ELF ${CMAKE_BINARY_DIR}/firmware/arm/ductus-arm.elf CACHE INTERNAL "")
set(arm_sources ${CMAKE_CURRENT_SOURCE_DIR}/main.c ${PROJECT_SOURCE_DIR}/firmware_link/src/framing.c)
add_custom_command(OUTPUT ${DUCTUS_ARM_ELF}
  COMMAND ${DUCTUS_AVR_GCC} -mmcu=atmega328p -DF_CPU=16000000UL -std=c11 -Os -Wall -Wextra -Wshadow
    -Wconversion -Wno-sign-conversion -ffunction-sections -fdata-sections -Wl,--gc-sections
    -I${CMAKE_CURRENT_SOURCE_DIR} -I${PROJECT_SOURCE_DIR}/firmware_link/include ${arm_sources} -o ${DUCTUS_ARM_ELF}
  COMMAND ${DUCTUS_AVR_SIZE} ${DUCTUS_ARM_ELF}
  DEPENDS ${arm_sources} ${CMAKE_CURRENT_SOURCE_DIR}/arm_config.h ${PROJECT_SOURCE_DIR}/firmware_link/include/ductus/firmware_link/framing.h
  COMMENT "Cross-compiling the ATmega328P arm firmware" VERBATIM)
add_custom_target(ductus_arm_firmware ALL DEPENDS ${DUCTUS_ARM_ELF})
