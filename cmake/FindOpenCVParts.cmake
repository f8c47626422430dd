# Finds the OpenCV modules the project uses (core, imgproc; imgcodecs, optional, only for the
# tests that compare with OpenCV's decoder) from Debian's per-module -dev packages, without the
# full libopencv-dev meta package. Defines OpenCV::<module> targets.
find_path(OpenCVParts_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
set(OpenCVParts_LIBS "")
foreach(m core imgproc imgcodecs)
  find_library(OpenCVParts_${m}_LIBRARY opencv_${m})
  if(OpenCVParts_${m}_LIBRARY AND NOT TARGET OpenCV::${m})
    add_library(OpenCV::${m} UNKNOWN IMPORTED)
    set_target_properties(OpenCV::${m} PROPERTIES IMPORTED_LOCATION ${OpenCVParts_${m}_LIBRARY}
                          INTERFACE_INCLUDE_DIRECTORIES ${OpenCVParts_INCLUDE_DIR})
  endif()
  list(APPEND OpenCVParts_LIBS ${OpenCVParts_${m}_LIBRARY})
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OpenCVParts REQUIRED_VARS OpenCVParts_INCLUDE_DIR
  OpenCVParts_core_LIBRARY OpenCVParts_imgproc_LIBRARY)
