# Generates the C++ and Python stubs of dfm.proto into the build tree (never committed).
set(DFM_PROTO "${CMAKE_CURRENT_SOURCE_DIR}/dfm.proto")
set(DFM_PROTO_CPP_DIR "${CMAKE_CURRENT_BINARY_DIR}/cpp")
set(DFM_PROTO_PY_DIR "${PROJECT_BINARY_DIR}/python")
file(MAKE_DIRECTORY "${DFM_PROTO_CPP_DIR}" "${DFM_PROTO_PY_DIR}")

set(DFM_PROTO_CPP_OUT
  "${DFM_PROTO_CPP_DIR}/dfm.pb.cc" "${DFM_PROTO_CPP_DIR}/dfm.pb.h"
  "${DFM_PROTO_CPP_DIR}/dfm.grpc.pb.cc" "${DFM_PROTO_CPP_DIR}/dfm.grpc.pb.h")
add_custom_command(
  OUTPUT ${DFM_PROTO_CPP_OUT}
  COMMAND protobuf::protoc
    -I "${CMAKE_CURRENT_SOURCE_DIR}"
    --cpp_out "${DFM_PROTO_CPP_DIR}"
    --grpc_out "${DFM_PROTO_CPP_DIR}"
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    "${DFM_PROTO}"
  DEPENDS "${DFM_PROTO}"
  COMMENT "protoc: C++ stubs of dfm.proto")

add_library(dfm_proto STATIC ${DFM_PROTO_CPP_OUT})
target_include_directories(dfm_proto PUBLIC "${DFM_PROTO_CPP_DIR}")
target_link_libraries(dfm_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_target_properties(dfm_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Python stubs for the `dfm` package (python_client/): build/python/dfm_pb2*.py.
add_custom_command(
  OUTPUT "${DFM_PROTO_PY_DIR}/dfm_pb2.py" "${DFM_PROTO_PY_DIR}/dfm_pb2_grpc.py"
  COMMAND protobuf::protoc
    -I "${CMAKE_CURRENT_SOURCE_DIR}"
    --python_out "${DFM_PROTO_PY_DIR}"
    --grpc_python_out "${DFM_PROTO_PY_DIR}"
    --plugin=protoc-gen-grpc_python=$<TARGET_FILE:gRPC::grpc_python_plugin>
    "${DFM_PROTO}"
  DEPENDS "${DFM_PROTO}"
  COMMENT "protoc: Python stubs of dfm.proto")
add_custom_target(dfm_python_stubs ALL
  DEPENDS "${DFM_PROTO_PY_DIR}/dfm_pb2.py" "${DFM_PROTO_PY_DIR}/dfm_pb2_grpc.py")
