# A C program embedding the generated tracking filter: CMake runs `estc gen --lang c` on
# the spec at build time (and again whenever the spec changes) and compiles the result
# with the program. Build it (scripts/test.sh does):
#   cargo build -p estc
#   cmake -S examples/c-tracking -B target/c-tracking -DESTC=$PWD/target/debug/estc
#   cmake --build target/c-tracking && target/c-tracking/c_tracking
cmake_minimum_required(VERSION 3.13)
project(c_tracking C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)

set(ESTC "estc" CACHE FILEPATH "The estc binary")
set(SPEC "${CMAKE_CURRENT_SOURCE_DIR}/../../estimator-spec/specs/tracking.est"
    CACHE FILEPATH "The filter's spec")
set(GENERATED "${CMAKE_CURRENT_BINARY_DIR}/generated")

add_custom_command(
  OUTPUT "${GENERATED}/tracking.h" "${GENERATED}/tracking.c"
  COMMAND "${ESTC}" gen "${SPEC}" --lang c --precision f32 -o "${GENERATED}"
  DEPENDS "${SPEC}"
  COMMENT "estc gen --lang c: the tracking filter as C99"
  VERBATIM)

add_executable(c_tracking main.c "${GENERATED}/tracking.c")
target_include_directories(c_tracking PRIVATE "${GENERATED}")
# -ffp-contract=off: the generated code's bits are the Rust module's only without fused
# multiply-adds (and without -ffast-math).
target_compile_options(c_tracking PRIVATE -ffp-contract=off -Wall -Wextra -Wpedantic -Werror)
# gcc, for speed: -O2 and shorter live ranges in the filter's long straight-line functions
# (fewer spills; measured on a Cortex-M4F, see the README's firmware figures). None of
# them changes a bit of the results. On a Cortex-M4F also add -mtune=cortex-r5 (gcc then
# selects the non-fused vmla/vmls, as LLVM does for the Rust build).
if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties("${GENERATED}/tracking.c" PROPERTIES COMPILE_OPTIONS
    "-O2;-fno-tree-sink;-fno-tree-pre;-fno-gcse;-fno-schedule-insns")
endif()
target_link_libraries(c_tracking PRIVATE m)
