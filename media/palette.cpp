// Median-cut palettes, nearest-colour lookup and Floyd-Steinberg dithering (see palette.hpp).
#include "media/palette.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace suhmo::media {

namespace {

std::uint8_t to8(float v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f)); }

// One occupied cell of the 5-bit-per-channel histogram: its coordinates and the sums of the
// 8-bit colours that fell into it (so a box's mean is the mean of its pixels, not of cell centres).
struct Cell {
  std::array<int, 3> at{};
  double count = 0;
  std::array<double, 3> sum{};
};

struct Box {
  size_t begin = 0, end = 0;  // range of cells
  double count = 0, error = 0;
  int axis = 0;               // the longest side
};

Box make_box(std::vector<Cell>& cells, size_t begin, size_t end) {
  Box b{begin, end};
  std::array<int, 3> lo{31, 31, 31}, hi{0, 0, 0};
  std::array<double, 3> sum{};
  for (size_t i = begin; i < end; ++i) {
    b.count += cells[i].count;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], cells[i].at[k]), hi[k] = std::max(hi[k], cells[i].at[k]);
      sum[k] += cells[i].sum[k];
    }
  }
  int extent = -1;
  for (int k = 0; k < 3; ++k)
    if (hi[k] - lo[k] > extent) extent = hi[k] - lo[k], b.axis = k;
  // Split priority: the squared error of the box's pixels around its mean (in cell units), so
  // large smooth regions get many entries and the few pixels of an outlier colour get one.
  for (size_t i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      const double d = cells[i].at[k] - sum[k] / b.count / 8.0;
      b.error += cells[i].count * d * d;
    }
  if (end - begin < 2) b.error = 0;
  return b;
}

}  // namespace

std::vector<Rgb8> median_cut_palette(const Image& image, int colours, std::span<const Rgb> reserved) {
  if (colours < 1 || colours > 256) throw std::invalid_argument("median_cut_palette: colours must be in [1, 256]");
  if (static_cast<int>(reserved.size()) >= colours) throw std::invalid_argument("median_cut_palette: too many reserved colours");
  std::vector<Rgb8> palette;
  for (const Rgb& c : reserved) palette.push_back({to8(c.r), to8(c.g), to8(c.b)});
  if (image.empty()) return palette;

  std::vector<int> slot(32 * 32 * 32, -1);
  std::vector<Cell> cells;
  for (int y = 0; y < image.height(); ++y)
    for (int x = 0; x < image.width(); ++x) {
      const Rgb p = image.at(x, y);
      const std::array<std::uint8_t, 3> v{to8(p.r), to8(p.g), to8(p.b)};
      const int key = ((v[0] >> 3) << 10) | ((v[1] >> 3) << 5) | (v[2] >> 3);
      if (slot[key] < 0) {
        slot[key] = static_cast<int>(cells.size());
        cells.push_back({{v[0] >> 3, v[1] >> 3, v[2] >> 3}});
      }
      Cell& c = cells[slot[key]];
      c.count += 1;
      for (int k = 0; k < 3; ++k) c.sum[k] += v[k];
    }

  const size_t wanted = static_cast<size_t>(colours) - palette.size();
  std::vector<Box> boxes{make_box(cells, 0, cells.size())};
  while (boxes.size() < wanted) {
    const auto worst = std::max_element(boxes.begin(), boxes.end(), [](const Box& a, const Box& b) { return a.error < b.error; });
    if (worst->error <= 0) break;  // every remaining box is one cell: the image has few colours
    const Box b = *worst;
    const int axis = b.axis;
    std::sort(cells.begin() + b.begin, cells.begin() + b.end,
              [axis](const Cell& p, const Cell& q) { return p.at[axis] < q.at[axis]; });
    // Weighted median, kept strictly inside so both halves are non-empty.
    double acc = 0;
    size_t cut = b.begin + 1;
    for (size_t i = b.begin; i + 1 < b.end; ++i) {
      acc += cells[i].count;
      cut = i + 1;
      if (acc >= b.count / 2) break;
    }
    *worst = make_box(cells, b.begin, cut);
    boxes.push_back(make_box(cells, cut, b.end));
  }
  for (const Box& b : boxes) {
    std::array<double, 3> sum{};
    for (size_t i = b.begin; i < b.end; ++i)
      for (int k = 0; k < 3; ++k) sum[k] += cells[i].sum[k];
    Rgb8 e{};
    for (int k = 0; k < 3; ++k) e[k] = static_cast<std::uint8_t>(std::lround(std::clamp(sum[k] / b.count, 0.0, 255.0)));
    palette.push_back(e);
  }
  return palette;
}

PaletteMap::PaletteMap(std::vector<Rgb8> palette) : palette_(std::move(palette)), cache_(64 * 64 * 64, -1) {
  if (palette_.empty() || palette_.size() > 256) throw std::invalid_argument("PaletteMap: a palette has 1..256 entries");
}

std::uint8_t PaletteMap::nearest(Rgb c) {
  auto cell = [](float v) { return std::clamp(static_cast<int>(v * 64.f), 0, 63); };
  const int r = cell(c.r), g = cell(c.g), b = cell(c.b);
  std::int16_t& hit = cache_[(r * 64 + g) * 64 + b];
  if (hit >= 0) return static_cast<std::uint8_t>(hit);
  // Cell centre in 8-bit units.
  const double cr = (r + 0.5) * 4, cg = (g + 0.5) * 4, cb = (b + 0.5) * 4;
  double best = std::numeric_limits<double>::infinity();
  int best_i = 0;
  for (size_t i = 0; i < palette_.size(); ++i) {
    const double dr = palette_[i][0] - cr, dg = palette_[i][1] - cg, db = palette_[i][2] - cb;
    const double d = dr * dr + dg * dg + db * db;
    if (d < best) best = d, best_i = static_cast<int>(i);
  }
  hit = static_cast<std::int16_t>(best_i);
  return static_cast<std::uint8_t>(best_i);
}

void floyd_steinberg(const Image& image, PaletteMap& map, std::vector<std::uint8_t>& indices,
                     const std::vector<std::uint8_t>* previous, float keep_tolerance) {
  const int w = image.width(), h = image.height();
  if (previous != nullptr && previous->size() != static_cast<size_t>(w) * h)
    throw std::invalid_argument("floyd_steinberg: previous indices of another size");
  const float keep2 = keep_tolerance * keep_tolerance;
  indices.assign(static_cast<size_t>(w) * h, 0);
  // Error carried into the current and the next row, one pixel of padding on each side.
  std::vector<Rgb> cur(static_cast<size_t>(w) + 2), next(static_cast<size_t>(w) + 2);
  const auto& pal = map.palette();
  for (int y = 0; y < h; ++y) {
    std::fill(next.begin(), next.end(), Rgb{});
    const bool forward = y % 2 == 0;  // serpentine: alternate directions to avoid drift streaks
    const int dir = forward ? 1 : -1;
    for (int i = 0; i < w; ++i) {
      const int x = forward ? i : w - 1 - i;
      const Rgb p = image.at(x, y), e = cur[x + 1];
      const Rgb want{std::clamp(p.r + e.r, 0.f, 1.f), std::clamp(p.g + e.g, 0.f, 1.f), std::clamp(p.b + e.b, 0.f, 1.f)};
      std::uint8_t k = map.nearest(want);
      if (previous != nullptr) {
        const auto& q = pal[(*previous)[static_cast<size_t>(y) * w + x]];
        const float dr = want.r - q[0] / 255.f, dg = want.g - q[1] / 255.f, db = want.b - q[2] / 255.f;
        if (dr * dr + dg * dg + db * db <= keep2) k = (*previous)[static_cast<size_t>(y) * w + x];
      }
      indices[static_cast<size_t>(y) * w + x] = k;
      const Rgb err{want.r - pal[k][0] / 255.f, want.g - pal[k][1] / 255.f, want.b - pal[k][2] / 255.f};
      auto spread = [](Rgb& to, Rgb e2, float f) { to.r += e2.r * f, to.g += e2.g * f, to.b += e2.b * f; };
      spread(cur[x + 1 + dir], err, 7.f / 16);
      spread(next[x + 1 - dir], err, 3.f / 16);
      spread(next[x + 1], err, 5.f / 16);
      spread(next[x + 1 + dir], err, 1.f / 16);
    }
    std::swap(cur, next);
  }
}

double psnr_db(const Image& a, const Image& b) {
  if (a.width() != b.width() || a.height() != b.height() || a.empty()) throw std::invalid_argument("psnr_db: sizes differ");
  double se = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) {
      const Rgb p = a.at(x, y), q = b.at(x, y);
      se += (p.r - q.r) * double(p.r - q.r) + (p.g - q.g) * double(p.g - q.g) + (p.b - q.b) * double(p.b - q.b);
    }
  const double mse = se / (3.0 * a.width() * a.height());
  return mse > 0 ? 10 * std::log10(1 / mse) : std::numeric_limits<double>::infinity();
}

}  // namespace suhmo::media
