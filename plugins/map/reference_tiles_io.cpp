#include "reference_tiles_io.hpp"

#include <fmt/format.h>

#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "combmap/map_io.hpp"

namespace combmap::map {
namespace {

constexpr char kMagic[8] = {'C', 'M', 'R', 'E', 'F', 'S', '0', '1'};

template <class T>
void Put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

}  // namespace

void WriteReferenceTiles(const std::filesystem::path& path, std::int64_t scan_id, const ReferenceTiles& references) {
  std::string out(kMagic, sizeof kMagic);
  Put<std::int64_t>(out, scan_id);
  Put<std::uint32_t>(out, static_cast<std::uint32_t>(references.size()));
  std::vector<unsigned char> png;
  for (const auto& [index, ref] : references) {
    Put<std::int32_t>(out, index);
    Put<double>(out, ref.position_mm.x());
    Put<double>(out, ref.position_mm.y());
    if (!cv::imencode(".png", ref.thumbnail, png))
      throw std::runtime_error(fmt::format("'{}': cannot encode the image of tile index {}", path.string(), index));
    Put<std::uint32_t>(out, static_cast<std::uint32_t>(png.size()));
    out.append(reinterpret_cast<const char*>(png.data()), png.size());
  }
  WriteFileAtomically(path, out);
}

std::optional<SavedReferences> ReadReferenceTiles(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t at = 0;
  auto get = [&](void* dst, std::size_t n, const char* what) {
    if (bytes.size() - at < n) throw std::runtime_error(fmt::format("reference images '{}': cut short in {}", path.string(), what));
    std::memcpy(dst, bytes.data() + at, n);
    at += n;
  };
  char magic[sizeof kMagic];
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw std::runtime_error(fmt::format("'{}' is not a combmap reference-image file", path.string()));
  get(magic, sizeof magic, "the magic");
  SavedReferences saved;
  std::uint32_t count = 0;
  get(&saved.scan_id, sizeof saved.scan_id, "the scan id");
  get(&count, sizeof count, "the count");
  for (std::uint32_t k = 0; k < count; ++k) {
    std::int32_t index = 0;
    double x = 0, y = 0;
    std::uint32_t n = 0;
    get(&index, sizeof index, "a tile index");
    get(&x, sizeof x, "a position");
    get(&y, sizeof y, "a position");
    get(&n, sizeof n, "an image size");
    std::vector<unsigned char> png(n);
    get(png.data(), n, "an image");
    ReferenceTile ref{cv::imdecode(png, cv::IMREAD_GRAYSCALE), {x, y}};
    if (ref.thumbnail.empty())
      throw std::runtime_error(fmt::format("reference images '{}': the image of tile index {} does not decode", path.string(), index));
    saved.references[index] = std::move(ref);
  }
  return saved;
}

}  // namespace combmap::map
