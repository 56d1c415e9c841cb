# CLI-level tests: run the built angioforce binary as a user would.
af_test(cli_simulate_test SOURCES simulate_cli_test.cpp DEPS af_io)
target_compile_definitions(cli_simulate_test PRIVATE AF_CLI_PATH="$<TARGET_FILE:angioforce>")
add_dependencies(cli_simulate_test angioforce)
af_test(cli_inspect_test SOURCES inspect_cli_test.cpp)
target_compile_definitions(cli_inspect_test PRIVATE AF_CLI_PATH="$<TARGET_FILE:angioforce>")
add_dependencies(cli_inspect_test angioforce)
