# The C# binding under Mono: compiles bindings/csharp/Runtime + Tests~/ConsoleTest.cs with mcs
# and runs it with mono against the built libangioforce.so, next to a trace written by the CLI.
# Prints "SKIP: ..." (ctest SKIP_REGULAR_EXPRESSION) when Mono is not installed
# (scripts/install-deps.sh test installs mono-devel).
#   cmake -DCLI=... -DLIBDIR=... -DSOURCE_DIR=... -DWORK_DIR=... [-DPRELOAD=...] -P this
# PRELOAD (sanitized builds): Mono is not sanitized, so it runs with the sanitizer runtime
# preloaded; leak detection is off for it, as Mono's own runtime does not free at exit (the C
# tests check the library for leaks).
find_program(MCS mcs)
find_program(MONO mono)
if(NOT MCS OR NOT MONO)
  message("SKIP: mono/mcs not installed (apt-get install mono-devel)")
  return()
endif()
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message("${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()
run(${CLI} simulate --scenario bend --out ${WORK_DIR}/bend.csv)
file(GLOB runtime ${SOURCE_DIR}/bindings/csharp/Runtime/*.cs)
run(${MCS} -nologo -warnaserror+ -r:System.Numerics.dll -out:${WORK_DIR}/ConsoleTest.exe ${runtime}
    ${SOURCE_DIR}/bindings/csharp/Tests~/ConsoleTest.cs)
# the Unity sample (the code of docs/embedding.md §5) compiles against the binding
set(sample ${SOURCE_DIR}/bindings/csharp/Samples~/HapticHandle/AngioforceHaptics.cs)
file(READ ${sample} sample_text)
file(READ ${SOURCE_DIR}/docs/embedding.md doc_text)
string(FIND "${doc_text}" "${sample_text}" at)
if(at LESS 0)
  message(FATAL_ERROR "docs/embedding.md does not show ${sample} as it is")
endif()
run(${MCS} -nologo -warnaserror+ -target:library -out:${WORK_DIR}/Sample.dll ${runtime}
    ${SOURCE_DIR}/tests/capi/unity_stub/UnityEngine.cs ${sample})
set(preload_env)
if(PRELOAD)
  set(preload_env "LD_PRELOAD=${PRELOAD}" ASAN_OPTIONS=detect_leaks=0)
endif()
run(${CMAKE_COMMAND} -E env LD_LIBRARY_PATH=${LIBDIR} ${preload_env} ${MONO} --debug ${WORK_DIR}/ConsoleTest.exe
    ${WORK_DIR}/bend.csv)
