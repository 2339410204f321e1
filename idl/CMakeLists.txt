# tag::idl, the wire contract: the DDS topic type (fastddsgen, from
# envelope.idl) and the protobuf payloads (protoc, from messages.proto), both
# generated at build time into the build tree (never committed).
set(TAG_GEN_DIR ${PROJECT_BINARY_DIR}/generated)
set(TAG_IDL_OUT ${TAG_GEN_DIR}/idl)
file(MAKE_DIRECTORY ${TAG_IDL_OUT})

find_program(TAG_FASTDDSGEN fastddsgen REQUIRED)
set(TAG_ENVELOPE_SRCS
  ${TAG_IDL_OUT}/envelope.cxx ${TAG_IDL_OUT}/envelope.h
  ${TAG_IDL_OUT}/envelopePubSubTypes.cxx ${TAG_IDL_OUT}/envelopePubSubTypes.h)
add_custom_command(
  OUTPUT ${TAG_ENVELOPE_SRCS}
  COMMAND ${TAG_FASTDDSGEN} -replace -d ${TAG_IDL_OUT} ${CMAKE_CURRENT_SOURCE_DIR}/envelope.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/envelope.idl
  COMMENT "fastddsgen envelope.idl"
  VERBATIM)

add_library(tag_idl STATIC ${TAG_ENVELOPE_SRCS} messages.proto)
add_library(tag::idl ALIAS tag_idl)
protobuf_generate(TARGET tag_idl LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${TAG_IDL_OUT})
target_include_directories(tag_idl PUBLIC ${TAG_GEN_DIR} ${TAG_IDL_OUT})
target_link_libraries(tag_idl PUBLIC fastrtps fastcdr protobuf::libprotobuf)
