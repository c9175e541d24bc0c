# C++ inference with an OpenVINO folder of tools/export.py (--backend openvino), against the OpenVINO runtime
# inside the `openvino` wheel (no torch):
#   cmake -S examples/openvino_cpp -B build/openvino_cpp \
#         -DOpenVINO_DIR="$(python -c 'import openvino, os; print(os.path.join(os.path.dirname(openvino.__file__), "cmake"))')"
#   cmake --build build/openvino_cpp
cmake_minimum_required(VERSION 3.18)
project(rgd3d_openvino_cpp LANGUAGES CXX)

find_package(OpenVINO REQUIRED COMPONENTS Runtime)

add_executable(rgd3d_ov_detect main.cpp)
target_compile_features(rgd3d_ov_detect PRIVATE cxx_std_17)
target_link_libraries(rgd3d_ov_detect PRIVATE openvino::runtime)
