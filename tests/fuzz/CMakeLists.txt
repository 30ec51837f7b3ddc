# libFuzzer targets, one per parser (docs/fuzzing.md). Built only with -DDUCTUS_FUZZ=ON and clang;
# `tools/fuzz build` configures build-fuzz/ that way.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
add_custom_target(fuzz_all)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/sim/src)
  # Each target links only the module it fuzzes, so the first targets can run while the rest build.
  if(name MATCHES "^fuzz_(machine)$")
    set(module ductus::motion)
  elseif(name MATCHES "^fuzz_(grbl_|ebb_|framing_|gcode_state)")
    set(module ductus::firmware_link)
  elseif(name MATCHES "^fuzz_(evemu|journal)$")
    set(module ductus::drivers)
  elseif(name MATCHES "^fuzz_sim_")
    set(module ductus::sim)
  else()
    set(module ductus::planner)
  endif()
  target_link_libraries(${name} PRIVATE ductus_options ${module} nlohmann_json::nlohmann_json Threads::Threads)
  if(name STREQUAL "fuzz_studio_api")
    # The studio API lives in the CLI's sources: compile the files it needs (not the HTTP server).
    foreach(file studio/studio_api studio/studio_plot connect preview plot_program motion_cli io inputs)
      target_sources(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tools/ductus/${file}.cpp)
    endforeach()
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tools/ductus)
    target_link_libraries(${name} PRIVATE ductus::planner ductus::motion ductus::firmware_link ductus::drivers ductus::sim
      CLI11::CLI11 pugixml::pugixml)
  endif()
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_all ${name})
endforeach()

# Writes tiny model files for the rmdn seed corpus (tools/fuzz corpus).
add_executable(seed_rmdn_model seed_rmdn_model.cpp)
target_link_libraries(seed_rmdn_model PRIVATE ductus_options ductus::planner)

# The regression tests of the findings (tests/<module>/test_fuzz_regressions.cpp), built here too so
# that the inputs also run under ASan/UBSan: build-fuzz/tests/fuzz/fuzz_regressions.
find_package(Catch2 2 QUIET)
if(Catch2_FOUND)
  file(GLOB regression_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*/test_fuzz_regressions.cpp)
  add_executable(fuzz_regressions ${regression_sources} ${PROJECT_SOURCE_DIR}/tests/test_main.cpp)
  target_include_directories(fuzz_regressions PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(fuzz_regressions PRIVATE ductus_options Catch2::Catch2 ductus::planner ductus::motion
    ductus::firmware_link ductus::drivers ductus::sim nlohmann_json::nlohmann_json Threads::Threads)
endif()
