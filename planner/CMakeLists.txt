ductus_module(planner PUBLIC_DEPS nlohmann_json::nlohmann_json PRIVATE_DEPS Eigen3::Eigen pugixml::pugixml)
# The ΣΛ kernel relies on vectorised libm (libmvec) calls, which glibc only declares under fast-math.
# It handles validated, finite data only; nothing in it tests for NaN or infinity.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/sigma_kernel.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffast-math")
# GCC 12 warns "'__Y' is used uninitialized" inside its own avx512fintrin.h when Eigen's tanh is
# inlined with -march=native (GCC bug 105593, fixed in 13): silence that one false positive there only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/rmdn_network.cpp PROPERTIES COMPILE_OPTIONS "-Wno-uninitialized")
endif()
