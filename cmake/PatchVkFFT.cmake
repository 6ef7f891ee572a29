# Debian's vkFFT.h (1.2.26) initialises glslang_resource_t positionally and lacks the nine
# mesh-shader *_ext fields that glslang 12 added before `limits`. We write a corrected copy
# into the build tree and put it first on VkFFT's include path; the system header is untouched.
find_file(VKFFT_HEADER vkFFT.h PATHS /usr/include /usr/local/include REQUIRED)
set(VKFFT_PATCHED_INCLUDE_DIR ${CMAKE_CURRENT_BINARY_DIR}/vkfft_patched)
file(READ ${VKFFT_HEADER} _vkfft_src)
set(_needle "/* .maxMeshViewCountNV = */ 4,")
string(FIND "${_vkfft_src}" "${_needle}" _pos)
if(_pos EQUAL -1)
  message(FATAL_ERROR "PatchVkFFT: ${VKFFT_HEADER} has no '${_needle}'; this VkFFT version needs a new patch")
endif()
string(FIND "${_vkfft_src}" "max_mesh_output_vertices_ext" _already)
if(_already EQUAL -1)
  string(REPLACE "${_needle}"
    "${_needle} 256, 256, 128, 128, 128, 128, 128, 128, 4, /* glslang 12 *_ext fields (dancegraph patch) */"
    _vkfft_src "${_vkfft_src}")
endif()
file(WRITE ${VKFFT_PATCHED_INCLUDE_DIR}/vkFFT.h.tmp "${_vkfft_src}")
file(COPY_FILE ${VKFFT_PATCHED_INCLUDE_DIR}/vkFFT.h.tmp ${VKFFT_PATCHED_INCLUDE_DIR}/vkFFT.h ONLY_IF_DIFFERENT)
