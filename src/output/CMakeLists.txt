# af_output: how every output file is written (docs/output-files.md). Below every module that
# writes a file; depends on nothing but the standard library and POSIX.
af_module(output SOURCES output_file.cpp)
