af_test(device_protocol_test SOURCES protocol_test.cpp DEPS af_device TIMEOUT 60)
af_test(device_link_test SOURCES link_test.cpp emulator_test.cpp DEPS af_device TIMEOUT 120)
# libFuzzer on the frame decoder for 60 s, part of the normal suite (skips without clang)
add_test(NAME device_fuzz_decoder
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${PROJECT_SOURCE_DIR} 60
                 ${CMAKE_CURRENT_BINARY_DIR}/fuzz)
set_tests_properties(device_fuzz_decoder PROPERTIES TIMEOUT 400 LABELS fuzz
                     SKIP_REGULAR_EXPRESSION "SKIP:")
