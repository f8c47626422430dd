# Tests of the PyTorch reference (tools/reference): Debian's python3 with python3-torch.
set(EP_REFERENCE_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch, numpy and cv2")

file(GLOB EP_REFERENCE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
list(SORT EP_REFERENCE_TESTS)
foreach(script ${EP_REFERENCE_TESTS})
  get_filename_component(stem ${script} NAME_WE)
  add_test(NAME reference_${stem} COMMAND ${EP_REFERENCE_PYTHON} ${script})
  set_tests_properties(reference_${stem} PROPERTIES
    TIMEOUT 120
    # exit code 77 = the test's data or interpreter is missing
    SKIP_RETURN_CODE 77
    ENVIRONMENT "EP_SOURCE_DIR=${CMAKE_SOURCE_DIR};PYTHONPATH=${CMAKE_SOURCE_DIR}/tools/reference;OMP_NUM_THREADS=1")
endforeach()
