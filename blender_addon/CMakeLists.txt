# The add-on as Blender installs it: cycles_filter.zip holding the Python package and a copy
# of libfilter.so and its OpenImageIO module (Preferences > Add-ons > Install, or unzip into $BLENDER_USER_SCRIPTS/addons).
file(GLOB ADDON_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cycles_filter/*.py)
set(ADDON_STAGE ${CMAKE_CURRENT_BINARY_DIR}/stage)
set(ADDON_ZIP ${CMAKE_CURRENT_BINARY_DIR}/cycles_filter.zip)
add_custom_command(OUTPUT ${ADDON_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${ADDON_STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ADDON_STAGE}/cycles_filter
  COMMAND ${CMAKE_COMMAND} -E copy ${ADDON_SOURCES} ${ADDON_STAGE}/cycles_filter/
  COMMAND ${CMAKE_COMMAND} -DFILE=${ADDON_STAGE}/cycles_filter/__init__.py
          -DVERSION=${PROJECT_VERSION_MAJOR},${PROJECT_VERSION_MINOR},${PROJECT_VERSION_PATCH}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/set_version.cmake
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:filter> ${ADDON_STAGE}/cycles_filter/libfilter.so.0.1
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:filter_oiio> ${ADDON_STAGE}/cycles_filter/
  COMMAND ${CMAKE_COMMAND} -E chdir ${ADDON_STAGE} ${CMAKE_COMMAND} -E tar cf ${ADDON_ZIP} --format=zip cycles_filter
  DEPENDS ${ADDON_SOURCES} filter filter_oiio ${CMAKE_CURRENT_SOURCE_DIR}/set_version.cmake
  COMMENT "Packaging the Blender add-on")
add_custom_target(addon ALL DEPENDS ${ADDON_ZIP})
install(FILES ${ADDON_ZIP} DESTINATION ${CMAKE_INSTALL_DATADIR}/cycles-filter)
