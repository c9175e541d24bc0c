# C++ inference with a package of tools/export.py, against the libtorch inside the torch wheel:
#   cmake -S examples/cpp_inference -B build/cpp_inference \
#         -DCMAKE_PREFIX_PATH="$(python -c 'import torch; print(torch.utils.cmake_prefix_path)')"
#   cmake --build build/cpp_inference
cmake_minimum_required(VERSION 3.18)
project(rgd3d_cpp_inference LANGUAGES CXX)

find_package(Torch REQUIRED)

add_executable(rgd3d_detect main.cpp)
target_compile_features(rgd3d_detect PRIVATE cxx_std_17)
target_compile_options(rgd3d_detect PRIVATE ${TORCH_CXX_FLAGS})
target_link_libraries(rgd3d_detect PRIVATE ${TORCH_LIBRARIES} ${CMAKE_DL_LIBS})
