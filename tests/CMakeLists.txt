find_package(Catch2 2 REQUIRED)
include(Catch)
# One test executable per module folder (tests/<module>/*.cpp) plus a shared main.
# Under ASan + UBSan at -O1 the network tests run 20× slower (the VTP sampling test: 13 s → 294 s on
# a 2-core machine), so the sanitizer build gives every test three times the time.
set(DUCTUS_TEST_TIMEOUT 300)
if(DUCTUS_SANITIZE)
  set(DUCTUS_TEST_TIMEOUT 900)
endif()
add_library(ductus_test_main OBJECT test_main.cpp)
target_link_libraries(ductus_test_main PUBLIC Catch2::Catch2)
foreach(module planner motion firmware_link drivers sim tools)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(sources)
    add_executable(test_${module} ${sources} $<TARGET_OBJECTS:ductus_test_main>)
    target_include_directories(test_${module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(test_${module} PRIVATE ductus_options Catch2::Catch2 ductus::planner ductus::motion
      ductus::firmware_link ductus::drivers ductus::sim nlohmann_json::nlohmann_json pugixml::pugixml Eigen3::Eigen Threads::Threads)
    target_compile_definitions(test_${module} PRIVATE
      DUCTUS_SHARED_DATA_DIR="${DUCTUS_SHARED_DATA_DIR}" DUCTUS_SOURCE_DATA_DIR="${DUCTUS_SOURCE_DATA_DIR}"
      DUCTUS_BINARY="$<TARGET_FILE:ductus>" DUCTUS_VERSION_STRING="${PROJECT_VERSION}")
    add_dependencies(test_${module} ductus)
    # The ML training tests get the ctest label "training" (Catch tags [train], [slow], [oneshot]), so
    # a pass can leave them out: ctest -LE training (scripts/sanitize.sh, SANITIZE_CTEST_ARGS).
    set(training_tests FALSE)
    foreach(source ${sources})
      # ctest cuts test names at ';' (a CMake list separator): such a test would silently never run.
      file(STRINGS ${source} unsplittable REGEX "TEST_CASE\\(\"[^\"]*;")
      if(unsplittable)
        message(FATAL_ERROR "${source}: a TEST_CASE name contains ';', which ctest cannot run: ${unsplittable}")
      endif()
      file(STRINGS ${source} tagged REGEX "\\[(train|slow|oneshot)\\]")
      if(tagged)
        set(training_tests TRUE)
      endif()
    endforeach()
    if(training_tests)
      catch_discover_tests(test_${module} TEST_PREFIX "${module}: " TEST_LIST test_${module}_fast
        TEST_SPEC "~[train]~[slow]~[oneshot]" PROPERTIES TIMEOUT ${DUCTUS_TEST_TIMEOUT})
      catch_discover_tests(test_${module} TEST_PREFIX "${module}: " TEST_LIST test_${module}_training
        TEST_SPEC "[train],[slow],[oneshot]" PROPERTIES TIMEOUT ${DUCTUS_TEST_TIMEOUT} LABELS training)
    else()
      catch_discover_tests(test_${module} TEST_PREFIX "${module}: " PROPERTIES TIMEOUT ${DUCTUS_TEST_TIMEOUT})
    endif()
  endif()
endforeach()

# The studio in a real browser (tests/browser/run.sh: headless Chromium via playwright-core), only on
# machines with node and Debian's chromium, so the suite still passes without them.
find_program(DUCTUS_NODE node)
if(DUCTUS_NODE AND EXISTS /usr/bin/chromium AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/browser/node_modules/playwright-core)
  add_test(NAME "browser: studio" COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh $<TARGET_FILE:ductus>
    ${CMAKE_BINARY_DIR}/studio-browser)
  set_tests_properties("browser: studio" PROPERTIES TIMEOUT 300)
endif()

# Installing (issue 23, docs/install.md): `cmake --install` into a scratch prefix (a fixture), what it
# holds, an external CMake project built and run against it, and the Debian package unpacked into a
# scratch root. Shell scripts in tests/install; their scratch space is under the build folder.
set(DUCTUS_INSTALL_TESTS ${CMAKE_BINARY_DIR}/install-tests)
add_test(NAME "install: cmake --install into a scratch prefix"
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/install_tree.sh ${CMAKE_BINARY_DIR} ${DUCTUS_INSTALL_TESTS}/prefix)
set_tests_properties("install: cmake --install into a scratch prefix" PROPERTIES FIXTURES_SETUP ductus_installed TIMEOUT 180)
add_test(NAME "install: binary, installed data, a man page per command, completions, udev rules, CMake package"
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/check_tree.sh ${DUCTUS_INSTALL_TESTS}/prefix)
add_test(NAME "install: an external CMake project finds, links and runs the installed libraries"
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer.sh ${DUCTUS_INSTALL_TESTS}/prefix
    ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer ${DUCTUS_INSTALL_TESTS}/consumer)
set_tests_properties("install: binary, installed data, a man page per command, completions, udev rules, CMake package"
  "install: an external CMake project finds, links and runs the installed libraries"
  PROPERTIES FIXTURES_REQUIRED ductus_installed TIMEOUT ${DUCTUS_TEST_TIMEOUT})
add_test(NAME "install: the Debian package, unpacked into a scratch root, runs on its own data"
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/deb.sh ${CMAKE_BINARY_DIR} ${DUCTUS_INSTALL_TESTS}/deb)
set_tests_properties("install: the Debian package, unpacked into a scratch root, runs on its own data" PROPERTIES TIMEOUT ${DUCTUS_TEST_TIMEOUT})
if(DUCTUS_SANITIZE)
  # Not in the ASan + UBSan pass: nobody ships or links against a sanitizer build, and the code they
  # run (compile, sim run, the libraries) is under the sanitizers in the CLI and module tests already.
  set_tests_properties("install: the Debian package, unpacked into a scratch root, runs on its own data"
    "install: an external CMake project finds, links and runs the installed libraries" PROPERTIES DISABLED TRUE)
endif()

# The ATmega328P arm firmware under simavr (issue 22): only when both the firmware (avr-gcc) and
# the harness (libsimavr-dev) are built. ctest label "avr" (ctest -L avr, or -LE avr to leave it out).
if(TARGET ductus-avr-harness AND TARGET ductus_arm_firmware)
  add_executable(test_avr avr/test_avr_firmware.cpp $<TARGET_OBJECTS:ductus_test_main>)
  target_include_directories(test_avr PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/firmware/arm)
  target_link_libraries(test_avr PRIVATE ductus_options Catch2::Catch2 nlohmann_json::nlohmann_json)
  target_compile_definitions(test_avr PRIVATE DUCTUS_BINARY="$<TARGET_FILE:ductus>"
    DUCTUS_AVR_HARNESS="$<TARGET_FILE:ductus-avr-harness>" DUCTUS_ARM_ELF="${DUCTUS_ARM_ELF}"
    DUCTUS_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data" DUCTUS_SOURCE_DATA_DIR="${DUCTUS_SOURCE_DATA_DIR}")
  add_dependencies(test_avr ductus ductus-avr-harness ductus_arm_firmware)
  # RUN_SERIAL: the emulator must keep real time (about a third of a core); next to other tests on a
  # small machine it falls behind the host's clock.
  catch_discover_tests(test_avr TEST_PREFIX "avr: " PROPERTIES TIMEOUT 120 LABELS avr RUN_SERIAL TRUE)
endif()
