# cmake -DNPM=... -DDIR=... -P NpmInstall.cmake: `npm ci` in DIR, then a stamp file. A failure
# (offline, say) is a warning, not a build error: the tests that need these clients then skip
# outside CI and fail under CI=true.
execute_process(COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error --prefix ${DIR} RESULT_VARIABLE rc)
if(rc EQUAL 0)
  file(TOUCH ${DIR}/node_modules/.dancegraph-installed)
else()
  message(WARNING "npm ci in ${DIR} failed (${rc}): the glTF client tests will skip")
endif()
