cmake_minimum_required(VERSION 3.25)
project(cad2skill VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(CAD2SKILL_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(CAD2SKILL_TESTS "Build the tests" ON)
option(CAD2SKILL_BENCH "Build the benchmarks" ON)
option(CAD2SKILL_FUZZ "Build only the libFuzzer targets of fuzz/ (clang: the fuzz preset)" OFF)

if(CAD2SKILL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# Third-party packages (all from Debian; scripts/install-deps.sh installs them).
find_package(Eigen3 3.3 CONFIG REQUIRED NO_MODULE)
find_package(fmt CONFIG REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(yaml-cpp CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(assimp 5.2 CONFIG REQUIRED)
find_package(Bullet MODULE REQUIRED)  # Debian's BulletConfig.cmake is broken; see TOOLCHAIN
find_package(Threads REQUIRED)

# OpenCASCADE (STEP/IGES): link the toolkits by name; its CMake config wants every module.
find_path(OCCT_INCLUDE_DIR STEPControl_Reader.hxx PATH_SUFFIXES opencascade REQUIRED)
set(OCCT_LIBRARIES TKSTEP TKSTEPBase TKSTEPAttr TKSTEP209 TKIGES TKXSBase TKMesh TKShHealing
    TKTopAlgo TKGeomAlgo TKBRep TKGeomBase TKG3d TKG2d TKMath TKernel)
set(OCCT_TEST_LIBRARIES TKPrim TKBO ${OCCT_LIBRARIES})

# Warnings for our own code only.
set(CAD2SKILL_WARNINGS -Wall -Wextra -Wpedantic -Wshadow)

# cad2skill_library(NAME SOURCES... DEPS ...): a static library per top-level folder.
function(cad2skill_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${CAD2SKILL_WARNINGS})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
endfunction()

if(CAD2SKILL_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
  # cad2skill_test(NAME SOURCES... LIBS ... LABEL unit|e2e)
  function(cad2skill_test name)
    cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
    if(NOT ARG_LABEL)
      set(ARG_LABEL unit)
    endif()
    add_executable(${name} ${ARG_SOURCES})
    target_compile_options(${name} PRIVATE ${CAD2SKILL_WARNINGS})
    target_compile_definitions(${name} PRIVATE
      CAD2SKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      CAD2SKILL_BINARY_DIR="${PROJECT_BINARY_DIR}")
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock)
    gtest_discover_tests(${name} PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
  endfunction()
endif()

if(CAD2SKILL_FUZZ)
  # Coverage-guided, with address and undefined-behaviour checks, over the modules the readers
  # of user files live in.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(core)
  add_subdirectory(assets)
  add_subdirectory(scene)
  add_subdirectory(detect)
  add_subdirectory(fuzz)
  return()
endif()

add_subdirectory(core)
add_subdirectory(assets)
add_subdirectory(recording)
add_subdirectory(scene)
add_subdirectory(physics_drop)
add_subdirectory(render)
add_subdirectory(annotate)
add_subdirectory(detect)
add_subdirectory(demo)
add_subdirectory(trajectory)
add_subdirectory(train_export)
add_subdirectory(dmp)
add_subdirectory(segmentation)
add_subdirectory(task)
add_subdirectory(pipeline)
add_subdirectory(cli)
add_subdirectory(fuzz)
if(CAD2SKILL_TESTS)
  add_subdirectory(tests)
endif()
if(CAD2SKILL_BENCH)
  add_subdirectory(bench)
endif()
