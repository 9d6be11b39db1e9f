# Fuzz targets (libFuzzer) for the three readers of untrusted files: the pipeline YAML, the
# recording manifest CSV and the .cmap map reader. libFuzzer comes with clang, not with the GCC
# the project builds with, so the targets are a project of their own (project/), compiled by
# Debian's clang++ with ASan/UBSan and coverage instrumentation from the same sources. Each runs
# for COMBMAP_FUZZ_SECONDS in the suite (run_fuzzer.sh), on the committed seeds in seeds/ plus the
# valid map files the map target writes; a finding fails the test and is kept in findings/.
# Without clang++ and its libFuzzer runtime configuring says so, and the tests are skipped (77).
set(COMBMAP_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz target runs in the suite")
find_program(COMBMAP_CLANGXX NAMES clang++ clang++-14)
set(fuzz_targets pipeline_yaml manifest_csv map_file)
set(have_libfuzzer OFF)
if(COMBMAP_CLANGXX)
  # libFuzzer's runtime is its own package (libclang-rt-14-dev): check that it links.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/probe.cpp
       "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }\n")
  execute_process(COMMAND ${COMBMAP_CLANGXX} -fsanitize=fuzzer ${CMAKE_CURRENT_BINARY_DIR}/probe.cpp
                          -o ${CMAKE_CURRENT_BINARY_DIR}/probe
                  RESULT_VARIABLE probe_result OUTPUT_QUIET ERROR_QUIET)
  if(probe_result EQUAL 0)
    set(have_libfuzzer ON)
  endif()
endif()

if(have_libfuzzer)
  message(STATUS "combmap: fuzz targets ON (${COMBMAP_CLANGXX} with libFuzzer, ${COMBMAP_FUZZ_SECONDS} s each in the suite)")
  include(ExternalProject)
  set(launcher "")
  if(COMBMAP_CCACHE)
    set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${COMBMAP_CCACHE})
  endif()
  ExternalProject_Add(combmap_fuzz_targets
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/project
    BINARY_DIR ${CMAKE_CURRENT_BINARY_DIR}/clang
    CMAKE_ARGS -G Ninja -DCMAKE_CXX_COMPILER=${COMBMAP_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
               -DCOMBMAP_SOURCE_DIR=${CMAKE_SOURCE_DIR} ${launcher}
    # One job: the outer build already runs two (the machine's cores).
    BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> --parallel 1
    BUILD_ALWAYS ON  # the sub-build itself decides what changed
    INSTALL_COMMAND "")
  foreach(t IN LISTS fuzz_targets)
    # A finding exits 1 (run_fuzzer.sh), never the skip code 77.
    combmap_add_script_test(fuzz.${t} LABELS fuzz TIMEOUT 300
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh ${CMAKE_CURRENT_BINARY_DIR}/clang/fuzz_${t}
              ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${t} ${COMBMAP_FUZZ_SECONDS} ${CMAKE_CURRENT_BINARY_DIR}/findings)
  endforeach()
else()
  message(STATUS "combmap: fuzz targets OFF: no clang++ whose -fsanitize=fuzzer links "
                 "(Debian: apt-get install clang libclang-rt-14-dev; scripts/install-deps.sh does); "
                 "the fuzz.* tests are skipped")
  foreach(t IN LISTS fuzz_targets)
    combmap_add_script_test(fuzz.${t} LABELS fuzz
      COMMAND sh -c "echo 'fuzz.${t}: not built: clang++ with libFuzzer (Debian: clang, libclang-rt-14-dev) is not installed' && exit 77")
  endforeach()
endif()
