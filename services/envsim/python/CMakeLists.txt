# tagenv: the simulator from Python (PettingZoo ParallelEnv, batched vector
# env).  _core is a pybind11 module over envsim_core and the Eigen policy; the
# package (tagenv/) is copied beside it into <build>/python, so
#   PYTHONPATH=<build>/python /usr/bin/python3 -c "import tagenv"
# works after the setup's build.  Debian's pybind11 2.10 with Debian's own
# interpreter (/usr/bin/python3: the one that sees numpy).
set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the interpreter tagenv is built for")
find_package(pybind11 2.10 CONFIG REQUIRED)

tag_cc_library(NAME batched_env
  HDRS batched_env.h
  SRCS batched_env.cc
  DEPS tag::envsim_core Threads::Threads)

set(TAGENV_DIR ${CMAKE_BINARY_DIR}/python/tagenv)
# NO_EXTRAS: pybind11's -flto makes GCC bytecode that the project's linker
# (lld) cannot read (the module came out empty); symbols hidden by hand.
pybind11_add_module(tagenv_core MODULE NO_EXTRAS tagenv_module.cc)
target_link_libraries(tagenv_core PRIVATE tag::batched_env)
target_compile_options(tagenv_core PRIVATE ${TAG_WARNING_FLAGS})
set_target_properties(tagenv_core PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${TAGENV_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# The Python side, copied at build time (edits show after the next build).
file(GLOB TAGENV_PY CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tagenv/*.py)
foreach(f ${TAGENV_PY})
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${TAGENV_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${TAGENV_DIR}/${name}
    DEPENDS ${f})
  list(APPEND TAGENV_PY_OUT ${TAGENV_DIR}/${name})
endforeach()
# The learners' presets, the one file (tagenv.learner_settings reads it).
set(TAGENV_PRESETS ${PROJECT_SOURCE_DIR}/deploy/configs/learner/presets.yaml)
add_custom_command(OUTPUT ${TAGENV_DIR}/presets.yaml
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${TAGENV_PRESETS} ${TAGENV_DIR}/presets.yaml
  DEPENDS ${TAGENV_PRESETS})
add_custom_target(tagenv ALL DEPENDS tagenv_core ${TAGENV_PY_OUT} ${TAGENV_DIR}/presets.yaml)

# A Python module is a shared object: the static libraries it takes in are
# built position-independent (the same code: -fPIC changes no arithmetic).
set_target_properties(tag_common tag_policy tag_envsim_core tag_batched_env
  PROPERTIES POSITION_INDEPENDENT_CODE ON)
