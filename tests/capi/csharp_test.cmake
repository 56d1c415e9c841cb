# The C# binding under Mono: compiles bindings/csharp/Runtime + Tests~/ConsoleTest.cs with mcs
# and runs it with mono against the built libangioforce.so, next to a trace written by the CLI.
# Prints "SKIP: ..." (ctest SKIP_REGULAR_EXPRESSION) when Mono is not installed
# (scripts/install-deps.sh test installs mono-devel).
#   cmake -DCLI=... -DLIBDIR=... -DSOURCE_DIR=... -DWORK_DIR=... -P this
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
run(${CMAKE_COMMAND} -E env LD_LIBRARY_PATH=${LIBDIR} ${MONO} --debug ${WORK_DIR}/ConsoleTest.exe
    ${WORK_DIR}/bend.csv)
