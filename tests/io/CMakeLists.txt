af_test(io_test
  SOURCES trace_test.cpp trajectory_csv_test.cpp weights_test.cpp scenario_test.cpp
          instrument_set_test.cpp
          task_scenario_test.cpp
  DEPS af_io)
