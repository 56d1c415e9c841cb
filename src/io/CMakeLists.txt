# af_io: scenario files, trajectory and trace CSV, weights.json (docs/scenario.md).

# Built-in scenarios, compiled in. The list is explicit (no GLOB): a new built-in is added here.
set(AF_BUILTIN_SCENARIOS straight stenosis bend aortic-arch straight-flow arch-left-subclavian
    arch-left-common-carotid arch-descending-aorta)
set(af_scenario_files "")
foreach(name ${AF_BUILTIN_SCENARIOS})
  list(APPEND af_scenario_files ${PROJECT_SOURCE_DIR}/scenarios/${name}.json)
endforeach()
string(REPLACE ";" "|" af_scenario_files_arg "${af_scenario_files}")
set(af_builtin_cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenarios.cpp)
add_custom_command(
  OUTPUT ${af_builtin_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${af_builtin_cpp} "-DFILES=${af_scenario_files_arg}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  DEPENDS ${af_scenario_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_scenarios.cmake
  COMMENT "Embedding the built-in scenarios"
  VERBATIM)

af_module(io
  SOURCES scenario.cpp trajectory_csv.cpp trace.cpp weights.cpp text_io.cpp ${af_builtin_cpp}
  DEPS af_output af_sim af_vessel af_instrument af_forces af_fusion af_mesh nlohmann_json::nlohmann_json)
target_include_directories(af_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
