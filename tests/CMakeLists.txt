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
      DUCTUS_BINARY="$<TARGET_FILE:ductus>")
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
