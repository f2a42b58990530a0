# suhmo_extract: landmark extraction from videos and photos (FFmpeg decoding + dlib 68-point
# face landmarks). Also gives suhmo_common its GIF support (giflib), because this folder is
# only added when media support is on (SUHMO_WITH_MEDIA) and the same packages come together
# (scripts/setup.sh). Without it, media/gif.cpp compiles to a stub that reports the missing support.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SUHMO_DLIB IMPORTED_TARGET dlib-1)
pkg_check_modules(SUHMO_FFMPEG IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
find_package(GIF 5)
if(NOT SUHMO_DLIB_FOUND OR NOT SUHMO_FFMPEG_FOUND OR NOT GIF_FOUND)
  message(FATAL_ERROR "SUHMO_WITH_MEDIA needs dlib (dlib-1), FFmpeg (libavformat, libavcodec, libswscale, "
                      "libavutil) and giflib: run scripts/setup.sh, or configure with -DSUHMO_WITH_MEDIA=OFF")
endif()

target_link_libraries(suhmo_common PUBLIC GIF::GIF)
target_compile_definitions(suhmo_common PUBLIC SUHMO_HAVE_GIFLIB)

set(SUHMO_DLIB_MODEL "/usr/share/dlib/shape_predictor_68_face_landmarks.dat" CACHE FILEPATH
    "Default dlib 68-point shape predictor (Debian libdlib-data); overridden by --model or $SUHMO_DLIB_MODEL")

add_library(suhmo_extract STATIC video_decoder.cpp video_encoder.cpp face_landmarks.cpp extract.cpp)
# dlib-1.pc lists its dependencies (BLAS, LAPACK, libpng, ...) as full paths, which the imported
# target turns into link *options* placed before the objects; pass them as libraries instead so
# they come after libdlib on the link line.
target_link_libraries(suhmo_extract PUBLIC suhmo_common
                      PRIVATE PkgConfig::SUHMO_DLIB ${SUHMO_DLIB_LDFLAGS_OTHER} PkgConfig::SUHMO_FFMPEG
                      $<BUILD_INTERFACE:suhmo_build_flags>)
target_compile_definitions(suhmo_extract PUBLIC SUHMO_HAVE_EXTRACT
                           PRIVATE SUHMO_DEFAULT_DLIB_MODEL="${SUHMO_DLIB_MODEL}")
