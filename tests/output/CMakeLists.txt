af_test(output_test SOURCES output_file_test.cpp DEPS af_output)
