#include <cmath>

#include "common.h"
#include "irmocap/io/bvh.h"
#include "irmocap/io/c3d.h"
#include "irmocap/io/csm.h"
#include "irmocap/io/point_kinds.h"
#include "irmocap/io/raw.h"
#include "irmocap/io/trc.h"

namespace irmocap::bindings {
namespace {

// (F, N, 3) float64 positions of `num_labels` markers -> frames and a flat vector.
size_t PositionsFromArray(const py::object& positions_mm, size_t num_labels, std::vector<Vec3d>* out) {
  auto positions = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(positions_mm);
  if (!positions || positions.ndim() != 3 || positions.shape(2) != 3 ||
      positions.shape(1) != static_cast<py::ssize_t>(num_labels)) {
    throw py::value_error("positions_mm must be an (F, N, 3) array with N = len(labels)");
  }
  const double* d = positions.data();
  const auto total = static_cast<size_t>(positions.shape(0) * positions.shape(1));
  out->clear();
  for (size_t i = 0; i < total; ++i) out->emplace_back(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
  return static_cast<size_t>(positions.shape(0));
}

// (R, 20, 3) joint positions (NaN = not found) -> skeletons.
std::vector<Skeleton> SkeletonsFromArray(const py::object& joints_mm) {
  auto joints = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(joints_mm);
  if (!joints || joints.ndim() != 3 || joints.shape(1) != static_cast<py::ssize_t>(kNumJoints) || joints.shape(2) != 3) {
    throw py::value_error("joints_mm must be an (R, 20, 3) array in JOINT_NAMES order (NaN = not found)");
  }
  std::vector<Skeleton> records(static_cast<size_t>(joints.shape(0)));
  auto a = joints.unchecked<3>();
  for (py::ssize_t r = 0; r < joints.shape(0); ++r)
    for (size_t j = 0; j < kNumJoints; ++j) {
      const auto jj = static_cast<py::ssize_t>(j);
      const Vec3d p(a(r, jj, 0), a(r, jj, 1), a(r, jj, 2));
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
        records[static_cast<size_t>(r)].Set(static_cast<Joint>(j), p);
    }
  return records;
}

// Labels + (F, N, 3) positions -> trajectories (what the TRC and CSM writers take).
void FillTrajectories(MarkerTrajectories* t, std::vector<std::string> labels, const py::object& positions_mm,
                      double rate_hz, uint32_t first_frame) {
  t->num_frames = PositionsFromArray(positions_mm, labels.size(), &t->positions_mm);
  t->rate_hz = rate_hz;
  t->first_frame = first_frame;
  t->labels = std::move(labels);
}

// Trajectories as the dict the readers return.
py::dict TrajectoriesDict(const MarkerTrajectories& t) {
  const auto frames = static_cast<py::ssize_t>(t.num_frames), markers = static_cast<py::ssize_t>(t.labels.size());
  py::array_t<double> positions({frames, markers, py::ssize_t{3}});
  if (!t.positions_mm.empty())
    std::copy(&t.positions_mm.data()->x, &t.positions_mm.data()->x + 3 * t.positions_mm.size(), positions.mutable_data());
  py::dict out;
  out["labels"] = t.labels;
  out["rate_hz"] = t.rate_hz;
  out["first_frame"] = t.first_frame;
  out["positions_mm"] = positions;
  return out;
}

}  // namespace

void BindIo(py::module_& m) {
  m.def(
      "read_c3d",
      [](const std::filesystem::path& path) {
        C3dPoints c3d;
        {
          py::gil_scoped_release release;
          c3d = ReadC3d(path);
        }
        const auto frames = static_cast<py::ssize_t>(c3d.num_frames), points = static_cast<py::ssize_t>(c3d.NumPoints());
        py::array_t<double> positions({frames, points, py::ssize_t{3}});
        py::array_t<float> residuals({frames, points});
        py::array_t<uint8_t> masks({frames, points});
        auto p = positions.mutable_unchecked<3>();
        auto r = residuals.mutable_unchecked<2>();
        auto k = masks.mutable_unchecked<2>();
        for (py::ssize_t f = 0; f < frames; ++f)
          for (py::ssize_t i = 0; i < points; ++i) {
            const size_t at = static_cast<size_t>(f * points + i);
            for (int c = 0; c < 3; ++c) p(f, i, c) = c3d.positions_mm[at][c];
            r(f, i) = c3d.residuals_mm[at];
            k(f, i) = c3d.camera_masks[at];
          }
        py::dict out;
        out["labels"] = c3d.labels;
        out["descriptions"] = c3d.descriptions;
        out["rate_hz"] = c3d.rate_hz;
        out["units"] = c3d.units;
        out["first_frame"] = c3d.first_frame;
        out["positions_mm"] = positions;
        out["residuals_mm"] = residuals;
        out["camera_masks"] = masks;
        out["point_kinds"] = c3d.point_kinds;
        py::list subjects;
        for (const C3dSubject& subject : c3d.subjects) {
          py::dict one;
          one["name"] = subject.name;
          one["label_prefix"] = subject.label_prefix;
          subjects.append(one);
        }
        out["subjects"] = subjects;
        return out;
      },
      py::arg("path"),
      "Read a C3D file's 3D points: {'labels', 'rate_hz', 'units', 'first_frame', 'positions_mm' (F, N, 3)\n"
      "in mm with NaN where invalid, 'residuals_mm' (F, N) -1 where invalid, 'camera_masks' (F, N),\n"
      "'point_kinds': per label 'marker' or the model output it is ('angle', 'force', 'moment', 'power',\n"
      "'scalar', 'reaction' as POINT:ANGLES ... list them; 'segment', 'centre of mass', 'joint centre' by\n"
      "Plug-in-Gait's names; 'model output': a further list POINT:TYPE_GROUPS names or POINT:MODELED_MARKERS),\n"
      "'subjects': [{'name', 'label_prefix'}] from the SUBJECTS group (people and props; empty if none)}.");
  m.def(
      "write_c3d",
      [](const std::filesystem::path& path, std::vector<std::string> labels, const py::object& positions_mm,
         double rate_hz, const py::object& residuals_mm, const py::object& camera_masks,
         std::vector<std::string> descriptions, uint32_t first_frame, bool overwrite,
         std::vector<std::string> point_kinds) {
        C3dPoints c3d;
        c3d.point_kinds = std::move(point_kinds);
        c3d.num_frames = PositionsFromArray(positions_mm, labels.size(), &c3d.positions_mm);
        c3d.rate_hz = rate_hz;
        c3d.first_frame = first_frame;
        c3d.labels = std::move(labels);
        c3d.descriptions = std::move(descriptions);
        const size_t total = c3d.positions_mm.size();
        if (!residuals_mm.is_none()) {
          auto r = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(residuals_mm);
          if (!r || static_cast<size_t>(r.size()) != total) throw py::value_error("residuals_mm must be (F, N)");
          c3d.residuals_mm.assign(r.data(), r.data() + total);
        }
        if (!camera_masks.is_none()) {
          auto k = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(camera_masks);
          if (!k || static_cast<size_t>(k.size()) != total) throw py::value_error("camera_masks must be (F, N)");
          c3d.camera_masks.assign(k.data(), k.data() + total);
        }
        py::gil_scoped_release release;
        WriteC3d(path, c3d, C3dWriteOptions{overwrite});
      },
      py::arg("path"), py::arg("labels"), py::arg("positions_mm"), py::arg("rate_hz"),
      py::arg("residuals_mm") = py::none(), py::arg("camera_masks") = py::none(),
      py::arg("descriptions") = std::vector<std::string>{}, py::arg("first_frame") = 1, py::arg("overwrite") = false,
      py::arg("point_kinds") = std::vector<std::string>{},
      "Write labelled 3D points (F, N, 3) mm as a C3D file (Intel float), atomically; NaN = invalid.\n"
      "Refuses to overwrite an existing file unless overwrite=True. point_kinds (one per label, as\n"
      "read_c3d gives them; empty: all markers) lists the angles, forces, moments, powers, scalars and\n"
      "reactions in POINT:ANGLES ... and POINT:TYPE_GROUPS, as Vicon Nexus does.");
  m.def(
      "read_trc",
      [](const std::filesystem::path& path) {
        TrcData trc;
        {
          py::gil_scoped_release release;
          trc = ReadTrc(path);
        }
        py::dict out = TrajectoriesDict(trc);
        out["units"] = trc.units;
        std::vector<std::string> kinds;  // a TRC has no lists: Plug-in-Gait's output names tell
        for (const std::string& label : trc.labels) kinds.emplace_back(PlugInGaitPointKind(label));
        MarkModelOutputsByShape(trc.labels, trc.positions_mm, &kinds);
        out["point_kinds"] = kinds;
        out["subjects"] = py::list();  // a TRC names no subjects
        return out;
      },
      py::arg("path"),
      "Read a TRC file: {'labels', 'rate_hz', 'units', 'first_frame', 'positions_mm' (F, N, 3) mm, NaN gaps,\n"
      "'point_kinds': per label 'marker' or, by Plug-in-Gait's output names, the model output it is,\n"
      "'subjects': [] (a TRC names none)}.");
  m.def(
      "write_trc",
      [](const std::filesystem::path& path, std::vector<std::string> labels, const py::object& positions_mm,
         double rate_hz, uint32_t first_frame, bool overwrite) {
        TrcData trc;
        FillTrajectories(&trc, std::move(labels), positions_mm, rate_hz, first_frame);
        py::gil_scoped_release release;
        WriteTrc(path, trc, overwrite);
      },
      py::arg("path"), py::arg("labels"), py::arg("positions_mm"), py::arg("rate_hz"), py::arg("first_frame") = 1,
      py::arg("overwrite") = false, "Write labelled markers (F, N, 3) mm as TRC, atomically; NaN = missing.");
  m.def(
      "read_csm",
      [](const std::filesystem::path& path) {
        MarkerTrajectories csm;
        {
          py::gil_scoped_release release;
          csm = ReadCsm(path);
        }
        return TrajectoriesDict(csm);
      },
      py::arg("path"), "Read a CSM file: {'labels', 'rate_hz', 'first_frame', 'positions_mm' (F, N, 3) mm, NaN = DROPOUT}.");
  m.def(
      "write_csm",
      [](const std::filesystem::path& path, std::vector<std::string> labels, const py::object& positions_mm,
         double rate_hz, uint32_t first_frame, bool overwrite) {
        MarkerTrajectories csm;
        FillTrajectories(&csm, std::move(labels), positions_mm, rate_hz, first_frame);
        py::gil_scoped_release release;
        WriteCsm(path, csm, overwrite);
      },
      py::arg("path"), py::arg("labels"), py::arg("positions_mm"), py::arg("rate_hz"), py::arg("first_frame") = 1,
      py::arg("overwrite") = false,
      "Write labelled markers or joints (F, N, 3) mm as a character studio CSM file, atomically; NaN = DROPOUT.");
  m.def(
      "write_raw",
      [](const std::filesystem::path& path, const py::object& joints_mm, double rate_hz, bool overwrite) {
        const std::vector<Skeleton> records = SkeletonsFromArray(joints_mm);
        py::gil_scoped_release release;
        WriteRaw(path, records, RawWriteOptions{overwrite, rate_hz});
      },
      py::arg("path"), py::arg("joints_mm"), py::arg("rate_hz") = 0.0, py::arg("overwrite") = false,
      "Write skeleton records (R, 20, 3) in the thesis' RAW format (header, count, one 'x y z' per joint).");
  m.def(
      "write_bvh",
      [](const std::filesystem::path& path, const py::object& joints_mm, const py::object& rotations, double rate_hz,
         double unit_mm, bool overwrite) {
        const std::vector<Skeleton> skeletons = SkeletonsFromArray(joints_mm);
        auto r = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(rotations);
        if (!r || r.ndim() != 4 || r.shape(0) != static_cast<py::ssize_t>(skeletons.size()) ||
            r.shape(1) != static_cast<py::ssize_t>(kNumJoints) || r.shape(2) != 3 || r.shape(3) != 3) {
          throw py::value_error("rotations must be an (R, 20, 3, 3) array of world_from_joint matrices (NaN = unknown), "
                                "one per record of joints_mm");
        }
        std::vector<BvhFrame> frames(skeletons.size());
        auto a = r.unchecked<4>();
        for (size_t f = 0; f < frames.size(); ++f) {
          frames[f].skeleton = skeletons[f];
          for (size_t j = 0; j < kNumJoints; ++j) {
            Mat3d m3;
            bool finite = true;
            for (int row = 0; row < 3; ++row)
              for (int col = 0; col < 3; ++col) {
                const double v = a(static_cast<py::ssize_t>(f), static_cast<py::ssize_t>(j), row, col);
                finite &= std::isfinite(v);
                m3[col][row] = v;
              }
            frames[f].rotations.known[j] = finite;
            if (finite) frames[f].rotations.world_from_joint[j] = m3;
          }
        }
        BvhWriteOptions options;
        options.rate_hz = rate_hz;
        options.unit_mm = unit_mm;
        options.overwrite = overwrite;
        py::gil_scoped_release release;
        WriteBvh(path, frames, options);
      },
      py::arg("path"), py::arg("joints_mm"), py::arg("rotations"), py::arg("rate_hz"), py::arg("unit_mm") = 10.0,
      py::arg("overwrite") = false,
      "Write a skeleton take as BVH: the H-Anim hierarchy, offsets from the measured segments, per-frame\n"
      "joint rotations (rotations = world_from_joint (R, 20, 3, 3), e.g. SkeletonFitter.fit_trial()['rotations']).\n"
      "unit_mm = 10 writes centimetres. Y up: world (x, y, z) -> (x, z, -y). Atomic; refuses to overwrite.");
  m.def(
      "read_raw",
      [](const std::filesystem::path& path) {
        const std::vector<Skeleton> records = ReadRaw(path);
        py::array_t<double> out({static_cast<py::ssize_t>(records.size()), static_cast<py::ssize_t>(kNumJoints), py::ssize_t{3}});
        auto a = out.mutable_unchecked<3>();
        for (size_t r = 0; r < records.size(); ++r)
          for (size_t j = 0; j < kNumJoints; ++j) {
            const auto p = records[r].Get(static_cast<Joint>(j));
            for (int k = 0; k < 3; ++k)
              a(static_cast<py::ssize_t>(r), static_cast<py::ssize_t>(j), k) = p ? (*p)[k] : std::nan("");
          }
        return out;
      },
      py::arg("path"), "Read a RAW skeleton file: (R, 20, 3) mm, NaN where a joint was not found.");
  m.def("raw_capacity", &RawRecordCapacity, py::arg("memory_budget_bytes"),
        "how many skeleton records fit into a memory budget (the capture limit of the RAW export)");
}

}  // namespace irmocap::bindings
