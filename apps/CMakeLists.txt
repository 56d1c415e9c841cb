# The angioforce CLI: one file per subcommand (apps/angioforce/cmd_<name>.cpp), each registering
# itself through apps/angioforce/commands.hpp. A command's file is compiled in when it exists.
set(AF_COMMANDS simulate inspect reference calibrate run emulate_device replay)
set(af_cli_sources angioforce/main.cpp angioforce/cli_common.cpp angioforce/web_ui.cpp)
set(af_cli_defs "")
foreach(cmd ${AF_COMMANDS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/angioforce/cmd_${cmd}.cpp)
    list(APPEND af_cli_sources angioforce/cmd_${cmd}.cpp)
    string(TOUPPER ${cmd} up)
    list(APPEND af_cli_defs AF_HAVE_CMD_${up}=1)
  endif()
endforeach()
add_executable(angioforce ${af_cli_sources})
target_compile_definitions(angioforce PRIVATE ${af_cli_defs})
target_link_libraries(angioforce PRIVATE af_options af_io af_sim af_mesh af_reference af_calib
                      af_device af_runtime af_web CLI11::CLI11 spdlog::spdlog Threads::Threads)
