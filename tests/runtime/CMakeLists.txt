af_test(runtime_lockfree_test SOURCES lockfree_test.cpp DEPS af_runtime TIMEOUT 60)
af_test(runtime_safety_test SOURCES safety_test.cpp channel_safety_test.cpp telemetry_test.cpp
        DEPS af_runtime TIMEOUT 60)
af_test(runtime_rt_thread_test SOURCES rt_thread_test.cpp DEPS af_runtime TIMEOUT 60)
af_test(runtime_session_test SOURCES session_test.cpp DEPS af_runtime af_io af_sim TIMEOUT 120)
af_test(runtime_device_session_test SOURCES device_session_test.cpp DEPS af_runtime af_device
        af_io af_sim TIMEOUT 180)
# `angioforce run` end to end: option checks, and the device's limit with a pty device
af_test(runtime_run_cli_test SOURCES run_cli_test.cpp DEPS af_device af_io TIMEOUT 120)
target_compile_definitions(runtime_run_cli_test PRIVATE AF_CLI_PATH="$<TARGET_FILE:angioforce>")
add_dependencies(runtime_run_cli_test angioforce)
af_test(runtime_feedback_test SOURCES feedback_test.cpp DEPS af_runtime af_io af_sim TIMEOUT 120)
# a version 2 device with several instrument channels driving a session
af_test(runtime_device_channels_test SOURCES device_channels_test.cpp DEPS af_runtime af_device
        af_io af_sim TIMEOUT 120)
af_test(runtime_task_test SOURCES task_test.cpp DEPS af_runtime TIMEOUT 60)
# the runtime with an instrument set: the coaxial step, a channel per instrument, the keys
af_test(runtime_instrument_set_test SOURCES instrument_set_test.cpp DEPS af_runtime af_device
        af_io af_sim TIMEOUT 180)
