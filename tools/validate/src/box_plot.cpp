#include "paonav/validate/box_plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

namespace paonav::validate {
namespace {

constexpr double kWidth = 1100;
constexpr double kHeight = 760;
constexpr double kLeft = 80, kRight = 170, kTop = 60, kGap = 70, kBottom = 60;

struct Rgb {
  double r, g, b;
};
constexpr Rgb kPalette[] = {{0.12, 0.47, 0.71}, {1.0, 0.50, 0.05}, {0.17, 0.63, 0.17}, {0.58, 0.40, 0.74},
                            {0.55, 0.34, 0.29}, {0.50, 0.50, 0.50}};

double niceLimit(const BoxPlotData& d) {
  double m = 0.5;
  for (const auto* group : {&d.anteversion, &d.inclination})
    for (const BoxSeries& s : *group)
      for (const ErrorStats& e : s.perCase) m = std::max({m, std::abs(e.p5), std::abs(e.p95), std::abs(e.median)});
  return std::ceil(m * 1.15 / 0.5) * 0.5;
}

void text(cairo_t* cr, double x, double y, const std::string& s, double size, double alignX = 0.0) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, s.c_str(), &ext);
  cairo_move_to(cr, x - alignX * ext.width, y);
  cairo_show_text(cr, s.c_str());
}

void panel(cairo_t* cr, const BoxPlotData& d, const std::vector<BoxSeries>& series, const std::string& label,
           double y0, double h, double limit) {
  const double x0 = kLeft, w = kWidth - kLeft - kRight;
  auto yOf = [&](double v) { return y0 + h / 2 - v / limit * (h / 2); };
  // Frame, grid and zero line.
  cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
  cairo_set_line_width(cr, 1);
  // About five grid lines each side of zero.
  double step = 0.25;
  for (double s : {0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0}) {
    step = s;
    if (limit / s <= 5.0) break;
  }
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  for (double v = -limit; v <= limit + 1e-9; v += step) {
    cairo_move_to(cr, x0, yOf(v));
    cairo_line_to(cr, x0 + w, yOf(v));
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    text(cr, x0 - 8, yOf(v) + 4, buf, 11, 1.0);
    cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
  }
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  const double dash[] = {4.0, 3.0};
  cairo_set_dash(cr, dash, 2, 0);
  cairo_move_to(cr, x0, yOf(0));
  cairo_line_to(cr, x0 + w, yOf(0));
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  cairo_rectangle(cr, x0, y0, w, h);
  cairo_stroke(cr);
  // Axis label.
  cairo_save(cr);
  cairo_move_to(cr, 22, y0 + h / 2);
  cairo_rotate(cr, -M_PI / 2);
  cairo_set_font_size(cr, 13);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, label.c_str(), &ext);
  cairo_rel_move_to(cr, -ext.width / 2, 0);
  cairo_show_text(cr, label.c_str());
  cairo_restore(cr);

  const size_t nCases = std::max<size_t>(1, d.cases.size());
  const double groupW = w / static_cast<double>(nCases);
  const size_t nSeries = std::max<size_t>(1, series.size());
  const double boxW = std::min(40.0, groupW * 0.8 / static_cast<double>(nSeries));
  for (size_t c = 0; c < d.cases.size(); ++c) {
    const double gx = x0 + groupW * (static_cast<double>(c) + 0.5);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text(cr, gx, y0 + h + 18, d.cases[c], 12, 0.5);
    for (size_t s = 0; s < series.size(); ++s) {
      if (c >= series[s].perCase.size()) continue;
      const ErrorStats& e = series[s].perCase[c];
      const Rgb col = kPalette[s % std::size(kPalette)];
      const double bx = gx - boxW * static_cast<double>(nSeries) / 2 + boxW * static_cast<double>(s) + 2;
      const double bw = boxW - 4;
      const double top = yOf(e.p95), bottom = yOf(e.p5);
      cairo_set_source_rgba(cr, col.r, col.g, col.b, 0.30);
      cairo_rectangle(cr, bx, top, bw, bottom - top);
      cairo_fill_preserve(cr);
      cairo_set_source_rgb(cr, col.r, col.g, col.b);
      cairo_set_line_width(cr, 1.5);
      cairo_stroke(cr);
      cairo_set_source_rgb(cr, 0.85, 0.05, 0.05);  // median: red, as in the paper
      cairo_set_line_width(cr, 2.5);
      cairo_move_to(cr, bx, yOf(e.median));
      cairo_line_to(cr, bx + bw, yOf(e.median));
      cairo_stroke(cr);
    }
  }
}

void draw(cairo_t* cr, const BoxPlotData& d) {
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  const double limit = niceLimit(d);
  const double h = (kHeight - kTop - kBottom - kGap) / 2;
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text(cr, kWidth / 2 - kRight / 2, 30, d.title, 16, 0.5);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  panel(cr, d, d.anteversion, "anteversion error (deg)", kTop, h, limit);
  panel(cr, d, d.inclination, "inclination error (deg)", kTop + h + kGap, h, limit);
  // Legend.
  const auto& series = d.anteversion.empty() ? d.inclination : d.anteversion;
  double ly = kTop + 10;
  for (size_t s = 0; s < series.size(); ++s) {
    const Rgb col = kPalette[s % std::size(kPalette)];
    cairo_set_source_rgba(cr, col.r, col.g, col.b, 0.30);
    cairo_rectangle(cr, kWidth - kRight + 20, ly, 18, 12);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, col.r, col.g, col.b);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    text(cr, kWidth - kRight + 44, ly + 11, series[s].mode, 12);
    ly += 22;
  }
  cairo_set_source_rgb(cr, 0.85, 0.05, 0.05);
  cairo_set_line_width(cr, 2.5);
  cairo_move_to(cr, kWidth - kRight + 20, ly + 6);
  cairo_line_to(cr, kWidth - kRight + 38, ly + 6);
  cairo_stroke(cr);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text(cr, kWidth - kRight + 44, ly + 11, "median", 12);
  text(cr, kWidth - kRight + 20, ly + 33, "box: 5th-95th pct", 11);
}

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};

Status drawTo(cairo_surface_t* raw, const BoxPlotData& d, const std::string& what) {
  std::unique_ptr<cairo_surface_t, SurfaceDeleter> surface(raw);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    return Error(ErrorCode::kIo, "cannot create " + what + ": " + cairo_status_to_string(cairo_surface_status(surface.get())));
  std::unique_ptr<cairo_t, ContextDeleter> cr(cairo_create(surface.get()));
  draw(cr.get(), d);
  if (cairo_status(cr.get()) != CAIRO_STATUS_SUCCESS)
    return Error(ErrorCode::kInternal, "drawing " + what + ": " + cairo_status_to_string(cairo_status(cr.get())));
  cr.reset();
  cairo_surface_flush(surface.get());
  return okStatus();
}

}  // namespace

Status writeBoxPlot(const BoxPlotData& d, const std::filesystem::path& png, const std::filesystem::path& svg) {
  if (!svg.empty()) {
    PAONAV_TRY(drawTo(cairo_svg_surface_create(svg.c_str(), kWidth, kHeight), d, svg.string()));
  }
  if (!png.empty()) {
    cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, static_cast<int>(kWidth), static_cast<int>(kHeight));
    std::unique_ptr<cairo_surface_t, SurfaceDeleter> keep(cairo_surface_reference(s));
    PAONAV_TRY(drawTo(s, d, png.string()));
    const cairo_status_t st = cairo_surface_write_to_png(keep.get(), png.c_str());
    if (st != CAIRO_STATUS_SUCCESS)
      return Error(ErrorCode::kIo, "cannot write " + png.string() + ": " + cairo_status_to_string(st));
  }
  return okStatus();
}

}  // namespace paonav::validate
