af_module(instrument SOURCES instrument.cpp)
