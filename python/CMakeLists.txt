# The Python module `qdecomp` (docs/python.md): the compiled part _qdecomp and the pure-Python
# package, assembled in ${CMAKE_BINARY_DIR}/python/qdecomp so that
#   PYTHONPATH=build/python /usr/bin/python3 -c "import qdecomp"
# works from the build tree; `cmake --install` puts the package in Python's dist-packages.
pybind11_add_module(_qdecomp MODULE NO_EXTRAS src/module.cpp)
target_link_libraries(_qdecomp PRIVATE qdecomp_core)
set_target_properties(_qdecomp PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/qdecomp)

file(GLOB QDECOMP_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/qdecomp/*.py)
set(QDECOMP_PY_COPIES)
foreach(src ${QDECOMP_PY_SOURCES})
  get_filename_component(fname ${src} NAME)
  set(dst ${CMAKE_BINARY_DIR}/python/qdecomp/${fname})
  add_custom_command(OUTPUT ${dst} COMMAND ${CMAKE_COMMAND} -E copy ${src} ${dst} DEPENDS ${src})
  list(APPEND QDECOMP_PY_COPIES ${dst})
endforeach()
add_custom_target(qdecomp_python ALL DEPENDS ${QDECOMP_PY_COPIES} _qdecomp)

set(QDECOMP_PYTHON_INSTALL_DIR
  "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
  CACHE STRING "Where `cmake --install` puts the qdecomp Python package (relative to the prefix)")
install(TARGETS _qdecomp LIBRARY DESTINATION ${QDECOMP_PYTHON_INSTALL_DIR}/qdecomp)
install(FILES ${QDECOMP_PY_SOURCES} DESTINATION ${QDECOMP_PYTHON_INSTALL_DIR}/qdecomp)

if(QDECOMP_BUILD_TESTS)
  add_test(NAME python COMMAND ${Python_EXECUTABLE} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/tests
    -p no:cacheprovider)
  set_tests_properties(python PROPERTIES LABELS "python"
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;QDECOMP_CLI=$<TARGET_FILE:qdecomp>;QDECOMP_ROOT=${CMAKE_SOURCE_DIR}")
endif()
