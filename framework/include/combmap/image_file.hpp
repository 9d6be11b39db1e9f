#pragma once
// Reading tile images from files and bag messages as 8-bit grey, refusing damaged ones.
//
// OpenCV decodes a truncated or byte-corrupted JPEG "successfully": libjpeg prints "Premature end
// of JPEG file" (no file name) and fills what is missing with grey, and the damaged tile goes on
// to give a few cells instead of its fifteen. Here JPEGs go through libjpeg with its warnings
// treated as errors; other formats through OpenCV.

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "combmap/export.hpp"

namespace combmap {

class COMBMAP_API ImageFileError : public std::runtime_error {
 public:
  ImageFileError(const std::string& label, const std::string& reason)
      : std::runtime_error("'" + label + "' " + reason), reason_(reason) {}
  // "cannot be decoded: damaged JPEG: Premature end of JPEG file", without the file's name.
  const std::string& reason() const { return reason_; }

 private:
  std::string reason_;
};

// The file as CV_8UC1. Throws ImageFileError "'<file>' <reason>" when it cannot be read or
// decoded, or (JPEG) when libjpeg warns about its data.
COMBMAP_API cv::Mat ReadGrayImage(const std::filesystem::path& file);
// Encoded bytes (a bag's CompressedImage): the same checks; `label` names them in messages.
COMBMAP_API cv::Mat DecodeGrayImage(const std::vector<std::uint8_t>& bytes, const std::string& label);

}  // namespace combmap
