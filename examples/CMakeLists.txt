# The examples against an installed libdfm, through its CMake package:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-examples
# (or without CMake: cc match_meshes.c $(pkg-config --cflags --libs dfm)).
cmake_minimum_required(VERSION 3.20)
project(dfm_examples C)
find_package(dfm 0.1 REQUIRED)
foreach(name match_meshes eigen_hks)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE dfm::dfm)
endforeach()
