cmake_minimum_required(VERSION 3.25)
project(lanefree VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LANEFREE_WERROR "Treat warnings as errors" OFF)
option(LANEFREE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(LANEFREE_BENCH "Build the benchmarks" ON)
# the Python module (build/python/lanefree, docs/python.md); not under the sanitizers,
# whose runtime would have to be preloaded into the interpreter
option(LANEFREE_PYTHON "Build the Python module" ON)
option(LANEFREE_TSAN "Build with ThreadSanitizer (the threaded tests: make test-tsan)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(LANEFREE_WERROR)
  add_compile_options(-Werror)
endif()
if(LANEFREE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LANEFREE_TSAN)
  if(LANEFREE_SANITIZE)
    message(FATAL_ERROR "LANEFREE_TSAN and LANEFREE_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
find_package(CLI11 CONFIG REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)

configure_file(src/lanefree/version.hpp.in ${CMAKE_BINARY_DIR}/generated/lanefree/version.hpp @ONLY)

file(GLOB LANEFREE_SOURCES CONFIGURE_DEPENDS src/lanefree/*.cpp)
add_library(lanefree_core STATIC ${LANEFREE_SOURCES})
# linked into the Python module as well; no semantic interposition keeps the
# library's own calls inlinable as in a non-PIC build
set_target_properties(lanefree_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(lanefree_core PRIVATE -fno-semantic-interposition)

# replay.html's template, compiled into the library (lanefree::replay_template())
set(LANEFREE_REPLAY_TEMPLATE ${CMAKE_SOURCE_DIR}/src/lanefree/replay_template.html)
set(LANEFREE_REPLAY_TEMPLATE_CPP ${CMAKE_BINARY_DIR}/generated/lanefree/replay_template.cpp)
add_custom_command(
  OUTPUT ${LANEFREE_REPLAY_TEMPLATE_CPP}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${LANEFREE_REPLAY_TEMPLATE} -DOUTPUT=${LANEFREE_REPLAY_TEMPLATE_CPP}
          -DSYMBOL=replay_template -DNAMESPACE=lanefree -P ${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake
  DEPENDS ${LANEFREE_REPLAY_TEMPLATE} ${CMAKE_SOURCE_DIR}/cmake/embed_file.cmake
  COMMENT "Embedding replay_template.html")
target_sources(lanefree_core PRIVATE ${LANEFREE_REPLAY_TEMPLATE_CPP})
target_include_directories(lanefree_core PUBLIC src ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(lanefree_core PUBLIC fmt::fmt nlohmann_json::nlohmann_json PkgConfig::TOMLPP Threads::Threads
                      ZLIB::ZLIB)

add_executable(lanefree src/cli/main.cpp)
target_link_libraries(lanefree PRIVATE lanefree_core CLI11::CLI11)

enable_testing()
file(GLOB LANEFREE_TESTS CONFIGURE_DEPENDS tests/*.cpp)
if(LANEFREE_TSAN)
  # ThreadSanitizer is for the threaded code: its tests alone (make test-tsan)
  set(LANEFREE_TESTS ${CMAKE_SOURCE_DIR}/tests/parallel_test.cpp)
endif()
add_executable(lanefree_tests ${LANEFREE_TESTS})
target_link_libraries(lanefree_tests PRIVATE lanefree_core GTest::gtest GTest::gtest_main)
target_compile_definitions(lanefree_tests PRIVATE LANEFREE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
include(GoogleTest)
gtest_discover_tests(lanefree_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "LANEFREE_BIN=$<TARGET_FILE:lanefree>")

# replay.html in a real browser (tests/browser; needs node, npm ci there, and /usr/bin/chromium);
# not under the sanitizers, where the binary is slow and the browser is the same
find_program(LANEFREE_NODE node)
if(LANEFREE_NODE AND NOT LANEFREE_SANITIZE)
  add_test(NAME BrowserReplay COMMAND ${LANEFREE_NODE} --test ${CMAKE_SOURCE_DIR}/tests/browser/replay.test.mjs)
  set_tests_properties(BrowserReplay PROPERTIES LABELS browser TIMEOUT 180
    ENVIRONMENT "LANEFREE_BIN=$<TARGET_FILE:lanefree>;LANEFREE_TEST_OUT=${CMAKE_BINARY_DIR}/test-output/browser")
endif()

# the Python package: the extension _lanefree and the pure-Python files of python/lanefree,
# together in build/python/lanefree (PYTHONPATH=build/python /usr/bin/python3 -c 'import lanefree')
if(LANEFREE_PYTHON AND NOT LANEFREE_SANITIZE)
  # Debian's interpreter, whose python3-* packages the module and the sweeps use
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  set(LANEFREE_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/lanefree)
  pybind11_add_module(lanefree_python MODULE python/module.cpp)
  set_target_properties(lanefree_python PROPERTIES OUTPUT_NAME _lanefree
                        LIBRARY_OUTPUT_DIRECTORY ${LANEFREE_PYTHON_DIR})
  target_link_libraries(lanefree_python PRIVATE lanefree_core)
  file(GLOB LANEFREE_PY_FILES CONFIGURE_DEPENDS python/lanefree/*.py)
  set(LANEFREE_PY_COPIES)
  foreach(f ${LANEFREE_PY_FILES})
    get_filename_component(n ${f} NAME)
    add_custom_command(OUTPUT ${LANEFREE_PYTHON_DIR}/${n}
                       COMMAND ${CMAKE_COMMAND} -E copy ${f} ${LANEFREE_PYTHON_DIR}/${n} DEPENDS ${f})
    list(APPEND LANEFREE_PY_COPIES ${LANEFREE_PYTHON_DIR}/${n})
  endforeach()
  add_custom_target(lanefree_python_files ALL DEPENDS ${LANEFREE_PY_COPIES})
endif()

if(LANEFREE_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB LANEFREE_BENCHES CONFIGURE_DEPENDS bench/*.cpp)
  if(LANEFREE_BENCHES)
    add_executable(lanefree_bench ${LANEFREE_BENCHES})
    target_link_libraries(lanefree_bench PRIVATE lanefree_core benchmark::benchmark)
    target_compile_definitions(lanefree_bench PRIVATE LANEFREE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  endif()
endif()
