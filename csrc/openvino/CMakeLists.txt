# The OpenVINO extension library librgd3d_openvino_ops.so: the OpenVINO ops over the torch-free CPU cores
# (csrc/ops/cpu/core/) and their PyTorch-frontend conversions. Built against the `openvino` wheel by
# tools/build_openvino_ops.sh (OpenVINO_DIR = the wheel's cmake folder); links OpenVINO's runtime only, no torch.
#
# The cores get the flags setup.py gives them in the torch library (-O3 -fwrapv, ISO C++20, so no FP
# contraction; csrc/ops/cpu/capability/ once per CPU capability with -fno-trapping-math, and on x86-64 again with
# -mavx2 -mfma), so both libraries run the same machine arithmetic and give the same bits.
cmake_minimum_required(VERSION 3.16)
project(rgd3d_openvino_ops LANGUAGES CXX)

find_package(OpenVINO REQUIRED COMPONENTS Runtime)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)  # only the extension entry point is exported
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

set(CSRC "${CMAKE_CURRENT_SOURCE_DIR}/..")
set(CORE_FLAGS -O3 -fwrapv)

# name -> extra flags of the per-capability sources, as _CPU_CAPABILITIES in setup.py.
set(CAPABILITIES default)
set(CAPABILITY_FLAGS_default -fno-trapping-math)
set(CORE_DEFINITIONS)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  list(APPEND CAPABILITIES avx2)
  set(CAPABILITY_FLAGS_avx2 -fno-trapping-math -mavx2 -mfma)
  list(APPEND CORE_DEFINITIONS RGD3D_HAVE_CPU_AVX2)
endif()

file(GLOB CAPABILITY_SOURCES CONFIGURE_DEPENDS "${CSRC}/ops/cpu/capability/*.cpp")
set(CAPABILITY_OBJECTS)
foreach(capability IN LISTS CAPABILITIES)
  add_library(rgd3d_cpu_${capability} OBJECT ${CAPABILITY_SOURCES})
  target_include_directories(rgd3d_cpu_${capability} PRIVATE "${CSRC}")
  target_compile_definitions(rgd3d_cpu_${capability} PRIVATE ${CORE_DEFINITIONS}
                             RGD3D_CPU_CAPABILITY=cpu_${capability})
  target_compile_options(rgd3d_cpu_${capability} PRIVATE ${CORE_FLAGS} ${CAPABILITY_FLAGS_${capability}})
  # Baseline first: where the variants share an inline library function, the linker keeps the baseline copy.
  list(APPEND CAPABILITY_OBJECTS $<TARGET_OBJECTS:rgd3d_cpu_${capability}>)
endforeach()

file(GLOB CORE_SOURCES CONFIGURE_DEPENDS "${CSRC}/ops/cpu/core/*.cpp")
file(GLOB OPENVINO_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_library(rgd3d_openvino_ops SHARED ${CORE_SOURCES} ${OPENVINO_SOURCES} ${CAPABILITY_OBJECTS})
target_include_directories(rgd3d_openvino_ops PRIVATE "${CSRC}")
target_compile_definitions(rgd3d_openvino_ops PRIVATE ${CORE_DEFINITIONS})
target_compile_options(rgd3d_openvino_ops PRIVATE ${CORE_FLAGS})
target_link_libraries(rgd3d_openvino_ops PRIVATE openvino::runtime)
target_link_options(rgd3d_openvino_ops PRIVATE -Wl,--no-undefined)
