// Image bytes through the query path: decoded as `seqloc localize` reads a frame (decode_image:
// the formats it takes, OpenCV's decoders, their size limit), then described with the default config (LDB over the
// grey and illumination-invariant channels) and the thumbnail method.
#include "features/describer.hpp"
#include "features/descriptor_config.hpp"
#include "fuzz_util.hpp"
#include "io/image_file.hpp"

namespace {
const seqloc::Describer& describer(bool thumbnail) {
  static const seqloc::Describer ldb(seqloc::DescriptorConfig{});
  static const seqloc::Describer thumb([] {
    seqloc::DescriptorConfig c;
    c.method = "thumbnail";
    return c;
  }());
  return thumbnail ? thumb : ldb;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  cv::Mat img;
  try {
    img = decode_image("fuzz input", data, size);
  } catch (const Error&) {
    return 0;  // a refusal (the query stream turns it into a FrameError)
  }
  for (bool thumbnail : {false, true}) {
    const Describer& d = describer(thumbnail);
    DescriptorMatrix out = d.kind() == DescriptorKind::Binary ? DescriptorMatrix::binary(1, d.dims())
                                                              : DescriptorMatrix::floats(1, d.dims());
    fuzz::expect_only_seqloc_errors([&] { d.describe(img, out, 0); });
  }
  return 0;
}
