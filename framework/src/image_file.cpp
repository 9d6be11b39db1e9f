#include "combmap/image_file.hpp"

// jpeglib.h needs FILE and size_t declared first.
#include <cstdio>
#include <csetjmp>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>

#include <jpeglib.h>

namespace combmap {
namespace {

bool IsJpeg(const std::vector<std::uint8_t>& b) { return b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF; }

struct JpegErrors {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void OnJpegError(j_common_ptr info) {
  auto* e = reinterpret_cast<JpegErrors*>(info->err);
  info->err->format_message(info, e->message);
  std::longjmp(e->jump, 1);
}

// Level -1 is a warning about corrupt data (libjpeg goes on with made-up pixels): an error here.
// Higher levels are trace messages.
void OnJpegMessage(j_common_ptr info, int level) {
  if (level < 0) OnJpegError(info);
}

// Only plain data lives between setjmp and the longjmp out of libjpeg; the Mat is made before.
bool DecodeJpeg(const std::vector<std::uint8_t>& bytes, cv::Mat* out, std::string* error) {
  jpeg_decompress_struct info;
  JpegErrors errors;
  info.err = jpeg_std_error(&errors.mgr);
  errors.mgr.error_exit = OnJpegError;
  errors.mgr.emit_message = OnJpegMessage;
  errors.message[0] = '\0';
  jpeg_create_decompress(&info);
  if (setjmp(errors.jump)) {
    jpeg_destroy_decompress(&info);
    *error = errors.message;
    return false;
  }
  jpeg_mem_src(&info, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  info.out_color_space = JCS_GRAYSCALE;
  jpeg_start_decompress(&info);
  out->create(static_cast<int>(info.output_height), static_cast<int>(info.output_width), CV_8UC1);
  while (info.output_scanline < info.output_height) {
    JSAMPROW row = out->ptr<std::uint8_t>(static_cast<int>(info.output_scanline));
    jpeg_read_scanlines(&info, &row, 1);
  }
  jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  return true;
}

cv::Mat Decode(const std::vector<std::uint8_t>& bytes, const std::string& label) {
  if (bytes.empty()) throw ImageFileError(label, "cannot be decoded: the file is empty (0 bytes)");
  cv::Mat image;
  if (IsJpeg(bytes)) {
    std::string error;
    if (!DecodeJpeg(bytes, &image, &error)) throw ImageFileError(label, "cannot be decoded: damaged JPEG: " + error);
    return image;
  }
  try {
    image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    throw ImageFileError(label, std::string("cannot be decoded: ") + e.what());
  }
  if (image.empty()) throw ImageFileError(label, "cannot be decoded (not an image OpenCV reads)");
  return image;
}

}  // namespace

cv::Mat ReadGrayImage(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ImageFileError(file.string(), "cannot be opened");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return Decode(bytes, file.string());
}

cv::Mat DecodeGrayImage(const std::vector<std::uint8_t>& bytes, const std::string& label) { return Decode(bytes, label); }

}  // namespace combmap
