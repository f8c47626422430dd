# Runs glslangValidator for one shader variant (invoked by ep_shader's custom command).
# glslangValidator prints errors on stdout together with the file name; show its output only
# when it fails, and fail the build then.
execute_process(COMMAND ${GLSLANG} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "glslang failed for ${SOURCE}:\n${out}${err}")
endif()
