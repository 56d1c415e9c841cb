# calibration of the fusion weights against reference traces, weights.json, the HTML/SVG report
af_module(calib SOURCES calibrate.cpp weights_json.cpp svg_plot.cpp report.cpp run.cpp
          DEPS af_io af_sim af_fusion nlohmann_json::nlohmann_json)
