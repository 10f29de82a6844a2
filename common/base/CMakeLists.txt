parallax_library(base
  SOURCES src/image_header.cpp src/log.cpp src/out_file.cpp src/printf.cpp
  PUBLIC_LINKS spdlog::spdlog)
