af_module(sim SOURCES model.cpp step.cpp simulate.cpp coaxial.cpp
          DEPS af_vessel af_instrument af_forces af_fusion)
