// NMEA 0183 reader: framing, the decoders and the epoch assembler. Checks that any chunking of
// the stream frames the same sentences with the same counts, that every accepted sentence holds
// its checksum and frames again to itself, that decoded values are in range, that a sentence the
// decoders refuse changes no fix, that fixes come in strictly increasing time with finite
// positions, and that the writer's epoch of a fix reads back at its position. Nothing may throw.
#include <cmath>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_common.hpp"
#include "vcm/drivers/nmea.hpp"
#include "vcm/drivers/nmea_writer.hpp"

namespace {

using namespace vcm::drivers;
using vcm::fuzz::require;

bool same_counts(const NmeaCounts& a, const NmeaCounts& b) {
  return a.lines == b.lines && a.sentences == b.sentences && a.bad_checksum == b.bad_checksum &&
         a.no_checksum == b.no_checksum && a.cut_off == b.cut_off && a.malformed == b.malformed;
}

void check_sentence(const NmeaSentence& s) {
  require(s.text.size() >= 4 && s.text[0] == '$', "a sentence starts with '$'");
  const std::string_view body = std::string_view(s.text).substr(1, s.text.size() - 4);
  require(s.text[s.text.size() - 3] == '*', "a sentence ends in *HH");
  require(nmea_checksum(body) == std::stoul(s.text.substr(s.text.size() - 2), nullptr, 16),
          "an accepted sentence holds its checksum");
  const std::vector<NmeaSentence> again = nmea_sentences(s.text + "\r\n");
  require(again.size() == 1 && again[0].text == s.text && again[0].fields == s.fields &&
              again[0].type == s.type && again[0].talker == s.talker,
          "an accepted sentence frames again to itself");
  std::string why;
  if (const auto g = decode_gga(s, &why); g && g->has_position) {
    require(std::abs(g->lat_deg) < 90.0 && std::abs(g->lon_deg) <= 180.0, "GGA position in range");
  }
  if (const auto r = decode_rmc(s, &why); r && r->has_velocity) {
    require(r->speed_mps >= 0.0 && std::isfinite(r->speed_mps), "RMC speed finite and >= 0");
  }
  if (const auto g = decode_gst(s, &why)) {
    require(g->sigma_lat_m >= 0.0 && g->sigma_lon_m >= 0.0, "GST sigmas >= 0");
  }
  if (const auto g = decode_gll(s, &why)) {
    require(g->utc_s >= 0.0 && g->utc_s < 86461.0, "GLL time of day in range");
  }
}

// False for a sentence of a decoded type that its decoder refuses.
bool decodes(const NmeaSentence& s) {
  if (s.type == "GGA") return decode_gga(s).has_value();
  if (s.type == "RMC") return decode_rmc(s).has_value();
  if (s.type == "GLL") return decode_gll(s).has_value();
  if (s.type == "GST") return decode_gst(s).has_value();
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    NmeaCounts whole;
    const std::vector<NmeaSentence> sentences = nmea_sentences(text, &whole);
    require(whole.sentences == sentences.size(), "counts.sentences is the number framed");

    // The same bytes in chunks whose lengths come from the input itself.
    NmeaReader reader;
    std::vector<NmeaSentence> chunked;
    size_t at = 0;
    while (at < size) {
      const size_t n = std::min<size_t>(size - at, 1 + data[at] % 23);
      reader.push(text.substr(at, n), &chunked);
      at += n;
    }
    reader.finish(&chunked);
    require(chunked.size() == sentences.size() && same_counts(reader.counts(), whole),
            "framing does not depend on the chunking");

    // A twin assembler that never sees the sentences the decoders refuse.
    NmeaGnss gnss, twin;
    std::vector<vcm::GnssFix> fixes, twin_fixes;
    for (size_t i = 0; i < sentences.size(); ++i) {
      require(chunked[i].text == sentences[i].text, "chunked sentences are the same");
      check_sentence(sentences[i]);
      gnss.add(sentences[i], &fixes);
      if (decodes(sentences[i])) twin.add(sentences[i], &twin_fixes);
    }
    gnss.flush(&fixes);
    twin.flush(&twin_fixes);
    require(fixes.size() == twin_fixes.size(), "a refused sentence changes no fix");
    for (size_t i = 0; i < fixes.size(); ++i) {
      require(fixes[i].t == twin_fixes[i].t && fixes[i].x == twin_fixes[i].x &&
                  fixes[i].y == twin_fixes[i].y && fixes[i].kind == twin_fixes[i].kind,
              "a refused sentence changes no fix");
    }
    for (size_t i = 0; i < fixes.size(); ++i) {
      const vcm::GnssFix& f = fixes[i];
      require(std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.t), "finite fix");
      require(f.kind != vcm::FixKind::kNone, "no fix of kind none");
      require(i == 0 || f.t > fixes[i - 1].t, "fix times strictly increase");
    }
    if (!fixes.empty() && gnss.plane()) {
      // The writer's sentences of the last fix decode back to its position.
      NmeaWriterOptions wo;
      wo.datum_lat_deg = gnss.plane()->lat0_deg();
      wo.datum_lon_deg = gnss.plane()->lon0_deg();
      vcm::GnssFix f = fixes.back();
      f.t = 0.0;
      NmeaGnssOptions ro;
      ro.datum_lat_deg = wo.datum_lat_deg;
      ro.datum_lon_deg = wo.datum_lon_deg;
      NmeaGnss back(ro);
      std::vector<vcm::GnssFix> out;
      for (const NmeaSentence& s : nmea_sentences(NmeaWriter(wo).epoch(f))) back.add(s, &out);
      back.flush(&out);
      require(out.size() == 1 && std::abs(out[0].x - f.x) < 0.01 && std::abs(out[0].y - f.y) < 0.01,
              "a written fix reads back at its position");
    }
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
