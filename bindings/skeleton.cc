#include <cmath>
#include <optional>

#include "common.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/mocap_parameters.h"
#include "irmocap/util/check.h"
#include "irmocap/skeleton/skeleton.h"
#include "irmocap/skeleton/initial_pose.h"
#include "irmocap/skeleton/multi_actor_fitter.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"

namespace irmocap::bindings {
namespace {

Joint JointArg(const std::string& name) {
  const auto joint = JointFromName(name);
  if (!joint) throw py::key_error("no joint '" + name + "'; the joints are irmocap.JOINT_NAMES");
  return *joint;
}

// (20, 3) float64, NaN where a joint is not set.
py::array_t<double> PositionsArray(const Skeleton& skeleton) {
  py::array_t<double> out({static_cast<py::ssize_t>(kNumJoints), py::ssize_t{3}});
  auto a = out.mutable_unchecked<2>();
  for (size_t j = 0; j < kNumJoints; ++j) {
    const auto p = skeleton.Get(static_cast<Joint>(j));
    for (int k = 0; k < 3; ++k) a(static_cast<py::ssize_t>(j), k) = p ? (*p)[k] : std::nan("");
  }
  return out;
}

// Rows with a non-finite coordinate are left out (C3D gaps); `rows` maps kept -> original row.
std::vector<Vec3d> FinitePoints(const py::handle& points_mm, std::vector<int32_t>* rows) {
  std::vector<Vec3d> all = ToVec3(points_mm, "points_mm"), kept;
  rows->clear();
  for (size_t i = 0; i < all.size(); ++i) {
    const Vec3d& p = all[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      kept.push_back(p);
      rows->push_back(static_cast<int32_t>(i));
    }
  }
  return kept;
}

ActorMotion MotionArg(const std::string& name) {
  if (name == "standing") return ActorMotion::kStanding;
  if (name == "waving") return ActorMotion::kWaving;
  if (name == "walking") return ActorMotion::kWalking;
  if (name == "tpose") return ActorMotion::kTPose;
  throw py::value_error("motion '" + name + "' is not one of 'standing', 'waving', 'walking', 'tpose'");
}


const MocapParameter& Parameter(const std::string& name) {
  if (const MocapParameter* p = FindMocapParameter(name)) return *p;
  throw py::key_error("no MoCap parameter '" + name + "': MocapConfig.parameters() lists them (e.g. tolerance_mm.arm)");
}

const char* KindName(MocapParameterKind kind) {
  static const char* const kNames[] = {"number", "integer", "bool", "vector", "text"};
  return kNames[static_cast<size_t>(kind)];
}

py::list ParameterList() {
  py::list out;
  for (const MocapParameter& p : MocapParameters()) {
    py::dict d;
    d["name"] = p.name;
    d["attribute"] = p.attribute;
    d["kind"] = KindName(p.kind());
    d["unit"] = p.unit;
    d["min"] = p.min;
    d["max"] = p.max;
    d["min_exclusive"] = p.min_exclusive;
    d["meaning"] = p.meaning;
    out.append(d);
  }
  return out;
}

py::object ParameterValue(MocapConfig& c, const MocapParameter& p) {
  const MocapParameterRef ref = p.field(c);
  if (auto* d = std::get_if<double*>(&ref)) return py::float_(**d);
  if (auto* i = std::get_if<int*>(&ref)) return py::int_(**i);
  if (auto* b = std::get_if<bool*>(&ref)) return py::bool_(**b);
  if (auto* v = std::get_if<Vec3d*>(&ref)) return py::cast(std::array<double, 3>{(*v)->x, (*v)->y, (*v)->z});
  return py::str(**std::get_if<std::string*>(&ref));
}

// Sets the value with the parameter's type (a bool is no number, a float with a fraction no
// integer); the range is not checked here (MocapConfig.set() and validate() do).
void SetParameterValue(MocapConfig& c, const MocapParameter& p, const py::object& value) {
  const MocapParameterRef ref = p.field(c);
  const bool is_bool = py::isinstance<py::bool_>(value);
  const bool is_number = !is_bool && (py::isinstance<py::int_>(value) || py::isinstance<py::float_>(value) ||
                                      py::hasattr(value, "__float__"));
  if (auto* d = std::get_if<double*>(&ref)) {
    if (!is_number) throw py::type_error(std::string(p.name) + " must be a number");
    **d = value.cast<double>();
  } else if (auto* i = std::get_if<int*>(&ref)) {
    if (!is_number) throw py::type_error(std::string(p.name) + " must be an integer");
    const double v = value.cast<double>();
    if (v != std::floor(v) || v < p.min || v > p.max) {
      throw py::value_error(StrCat(p.name, " = ", std::string(py::str(value)), ": must be an integer from ",
                                   static_cast<long long>(p.min), " to ", static_cast<long long>(p.max)));
    }
    **i = static_cast<int>(v);
  } else if (auto* b = std::get_if<bool*>(&ref)) {
    if (!is_bool) throw py::type_error(std::string(p.name) + " must be True or False");
    **b = value.cast<bool>();
  } else if (auto* v = std::get_if<Vec3d*>(&ref)) {
    **v = ToVec3Single(value, p.name);
  } else {
    if (!py::isinstance<py::str>(value)) throw py::type_error(std::string(p.name) + " must be a string");
    **std::get_if<std::string*>(&ref) = value.cast<std::string>();
  }
}
}  // namespace

void BindSkeleton(py::module_& m) {
  py::class_<LimbDistances>(m, "LimbDistances", "Marker distances along one side's limbs (mm).")
      .def(py::init<>())
      .def_readwrite("shoulder_elbow_mm", &LimbDistances::shoulder_elbow_mm)
      .def_readwrite("elbow_wrist_mm", &LimbDistances::elbow_wrist_mm)
      .def_readwrite("hip_knee_mm", &LimbDistances::hip_knee_mm)
      .def_readwrite("knee_ankle_mm", &LimbDistances::knee_ankle_mm)
      .def_readwrite("ankle_foot_mm", &LimbDistances::ankle_foot_mm)
      .def_readwrite("wrist_band_mm", &LimbDistances::wrist_band_mm,
                     "two-marker wrist band: the markers' distance (0: one wrist marker)");

  py::class_<SegmentTolerances>(m, "SegmentTolerances",
                                "Per-segment sphere-shell tolerances (mm); 0 = the arm or leg accuracy.")
      .def(py::init<>())
      .def_readwrite("shoulder_elbow_mm", &SegmentTolerances::shoulder_elbow_mm)
      .def_readwrite("elbow_wrist_mm", &SegmentTolerances::elbow_wrist_mm)
      .def_readwrite("hip_knee_mm", &SegmentTolerances::hip_knee_mm)
      .def_readwrite("knee_ankle_mm", &SegmentTolerances::knee_ankle_mm)
      .def_readwrite("ankle_foot_mm", &SegmentTolerances::ankle_foot_mm)
      .def_readwrite("wrist_band_mm", &SegmentTolerances::wrist_band_mm, "band distance tolerance (0: 10 mm)");

  py::class_<LimbModel>(m, "LimbModel", "A rigid model on a limb segment that gives a joint (skips the shell search).")
      .def(py::init([](std::string joint, std::string model, const py::object& joint_in_model_mm,
                       const py::object& parent_in_model_mm) {
             LimbModel limb{std::move(joint), std::move(model), ToVec3Single(joint_in_model_mm, "joint_in_model_mm"), {}};
             if (!parent_in_model_mm.is_none()) limb.parent_in_model_mm = ToVec3Single(parent_in_model_mm, "parent_in_model_mm");
             return limb;
           }),
           py::arg("joint"), py::arg("model"), py::arg("joint_in_model_mm"), py::arg("parent_in_model_mm") = py::none())
      .def_readwrite("joint", &LimbModel::joint)
      .def_readwrite("model", &LimbModel::model)
      .def_property(
          "joint_in_model_mm", [](const LimbModel& l) { return py::array_t<double>(3, &l.joint_in_model_mm.x); },
          [](LimbModel& l, const py::object& v) { l.joint_in_model_mm = ToVec3Single(v, "joint_in_model_mm"); })
      .def_property(
          "parent_in_model_mm",
          [](const LimbModel& l) -> py::object {
            if (!l.parent_in_model_mm) return py::none();
            return py::array_t<double>(3, &l.parent_in_model_mm->x);
          },
          [](LimbModel& l, const py::object& v) {
            if (v.is_none()) l.parent_in_model_mm.reset();
            else l.parent_in_model_mm = ToVec3Single(v, "parent_in_model_mm");
          },
          "the joint above, in the model's frame as the static showed it (None: not taught)");

  py::class_<MaxStep>(m, "MaxStep", "Largest plausible movement per frame of each joint class (mm).")
      .def(py::init<>())
      .def_readwrite("head_mm", &MaxStep::head_mm)
      .def_readwrite("body_mm", &MaxStep::body_mm)
      .def_readwrite("elbow_mm", &MaxStep::elbow_mm)
      .def_readwrite("wrist_mm", &MaxStep::wrist_mm)
      .def_readwrite("knee_mm", &MaxStep::knee_mm)
      .def_readwrite("ankle_mm", &MaxStep::ankle_mm)
      .def_readwrite("foot_mm", &MaxStep::foot_mm);

  py::class_<MocapConfig> config(m, "MocapConfig", "The actor configuration of the MoCap module (.mocap, SYSTEM.md §6).");
  config.def(py::init<>(), "all defaults")
      .def("__copy__", [](const MocapConfig& c) { return MocapConfig(c); })
      .def("__deepcopy__", [](const MocapConfig& c, const py::dict&) { return MocapConfig(c); }, py::arg("memo"))
      .def_static("load", &MocapConfig::Load, py::arg("path"), "read a .mocap file; FileError names the key")
      .def("save", &MocapConfig::Save, py::arg("path"), "write atomically (ValueError if invalid)")
      .def("to_toml", &MocapConfig::ToToml)
      .def("listing", &MocapConfig::Listing, "every parameter, one per line (view/print all parameters)")
      .def("validate", &MocapConfig::Validate, "the first problem as a message, or None")
      .def_static("parameters", &ParameterList,
                  "Every parameter (mocap_parameters.h): [{'name': 'tolerance_mm.arm', 'attribute':\n"
                  "'arm_accuracy_mm', 'kind': 'number'|'integer'|'bool'|'vector'|'text', 'unit', 'min', 'max',\n"
                  "'min_exclusive', 'meaning'}], in the .mocap file's order.")
      .def("get", [](MocapConfig& c, const std::string& name) { return ParameterValue(c, Parameter(name)); },
           py::arg("name"), "A parameter's value by its .mocap name ('tolerance_mm.arm') or attribute.")
      .def(
          "set",
          [](MocapConfig& c, const std::string& name, const py::object& value) {
            const MocapParameter& p = Parameter(name);
            MocapConfig changed = c;
            SetParameterValue(changed, p, value);
            if (auto problem = p.Check(changed)) throw py::value_error(*problem);
            c = std::move(changed);
          },
          py::arg("name"), py::arg("value"), "Sets one parameter; ValueError (nothing changed) outside its range.");
  // One property per top-level parameter; the nested ones (left.elbow_wrist_mm, max_step.head_mm,
  // segment_tolerance.*) live in their structs' classes.
  for (const MocapParameter& p : MocapParameters()) {
    if (std::string_view(p.attribute).find('.') != std::string_view::npos) continue;
    const MocapParameter* parameter = &p;
    config.def_property(
        p.attribute, [parameter](MocapConfig& c) { return ParameterValue(c, *parameter); },
        [parameter](MocapConfig& c, const py::object& value) { SetParameterValue(c, *parameter, value); },
        (std::string(p.meaning) + (p.unit[0] ? std::string(" (") + p.unit + ")" : "")).c_str());
  }
  config.def_readwrite("left", &MocapConfig::left)
      .def_readwrite("right", &MocapConfig::right)
      .def_readwrite("segment_tolerance", &MocapConfig::segment_tolerance)
      .def_readwrite("max_step", &MocapConfig::max_step)
      .def_readwrite("limb_models", &MocapConfig::limb_models, "rigid models on limb segments (list of LimbModel)");

  py::class_<Skeleton>(m, "Skeleton", "The 20 H-Anim joints (world mm); skeleton['l_wrist'] is (3,) or None.")
      .def(py::init<>())
      .def("__getitem__",
           [](const Skeleton& s, const std::string& name) -> py::object {
             const auto p = s.Get(JointArg(name));
             if (!p) return py::none();
             return py::array_t<double>(3, &p->x);
           })
      .def("__setitem__", [](Skeleton& s, const std::string& name, const py::object& position_mm) {
        s.Set(JointArg(name), ToVec3Single(position_mm, "position_mm"));
      })
      .def("__contains__", [](const Skeleton& s, const std::string& name) { return s.IsSet(JointArg(name)); })
      .def("is_set", [](const Skeleton& s, const std::string& name) { return s.IsSet(JointArg(name)); }, py::arg("joint"))
      .def_property_readonly("is_complete", &Skeleton::IsComplete)
      .def_property_readonly("num_set", &Skeleton::NumSet)
      .def_property_readonly("positions_mm", &PositionsArray, "(20, 3) in JOINT_NAMES order, NaN where not set")
      .def("__repr__", [](const Skeleton& s) {
        return "Skeleton(" + std::to_string(s.NumSet()) + "/20 joints" + (s.IsComplete() ? ", complete)" : ")");
      });

  py::class_<SkeletonFit>(m, "SkeletonFit", "One frame's fit: skeleton, status, and which point became which joint.")
      .def_property_readonly("status", [](const SkeletonFit& f) { return std::string(FitStatusName(f.status)); })
      .def_property_readonly("fitted", [](const SkeletonFit& f) { return f.status == FitStatus::kFitted; })
      .def_readonly("skeleton", &SkeletonFit::skeleton)
      .def_property_readonly(
          "point_of_joint",
          [](const SkeletonFit& f) { return py::array_t<int32_t>(static_cast<py::ssize_t>(kNumJoints), f.point_of_joint.data()); },
          "(20,) int32: index of the input point each joint came from, -1 = none/computed")
      .def_property_readonly("labels",
                             [](const SkeletonFit& f) {
                               py::dict d;
                               for (size_t j = 0; j < kNumJoints; ++j)
                                 if (f.point_of_joint[j] >= 0)
                                   d[py::str(std::string(JointName(static_cast<Joint>(j))))] = f.point_of_joint[j];
                               return d;
                             },
                             "{joint name: point index} for the joints taken from a point")
      .def_property_readonly("world_from_head", [](const SkeletonFit& f) { return MatToArray(f.world_from_head); })
      .def_property_readonly(
          "rotations",
          [](const SkeletonFit& f) {
            py::array_t<double> out({static_cast<py::ssize_t>(kNumJoints), py::ssize_t{3}, py::ssize_t{3}});
            auto a = out.mutable_unchecked<3>();
            for (size_t j = 0; j < kNumJoints; ++j)
              for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c)
                  a(static_cast<py::ssize_t>(j), r, c) = f.rotations.known[j] ? f.rotations.world_from_joint[j][c][r] : std::nan("");
            return out;
          },
          "(20, 3, 3) world_from_joint per joint (H-Anim frames, JOINT_NAMES order), NaN where unknown")
      .def(
          "local_rotation",
          [](const SkeletonFit& f, const std::string& joint) -> py::object {
            const auto local = f.rotations.Local(JointArg(joint));
            return local ? py::object(MatToArray(*local)) : py::object(py::none());
          },
          py::arg("joint"), "parent_from_joint (3, 3) in the H-Anim hierarchy, or None")
      .def_readonly("head_from_past", &SkeletonFit::head_from_past)
      .def_readonly("body_predicted", &SkeletonFit::body_predicted, "a torso model's pose was predicted (not seen)")
      .def_readonly("body_followed", &SkeletonFit::body_followed,
                    "the torso continues the last frames' (the tilt rule did not judge it)")
      .def_property_readonly(
          "predicted",
          [](const SkeletonFit& f) {
            py::list names;
            for (size_t j = 0; j < kNumJoints; ++j)
              if (f.predicted[j]) names.append(std::string(JointName(static_cast<Joint>(j))));
            return names;
          },
          "joints placed at a hidden marker's predicted position")
      .def_readonly("history_dropped", &SkeletonFit::history_dropped)
      .def_readonly("legs_swapped", &SkeletonFit::legs_swapped)
      .def_readonly("joints_across_spine", &SkeletonFit::joints_across_spine)
      .def_readonly("wrist_band_partner", &SkeletonFit::wrist_band_partner,
                    "left, right: the second wrist band marker's point, or -1")
      .def_readonly("candidates", &SkeletonFit::candidates, "chains found: left arm, right arm, left leg, right leg");

  py::class_<SkeletonFitter>(m, "SkeletonFitter",
                             "Unlabeled 3D markers -> models -> 20-joint skeleton (SYSTEM.md §5). One per actor.")
      .def(py::init([](std::vector<RigidModel> models, std::optional<MocapConfig> config, bool track,
                       double track_radius_mm, int coast_frames) {
             ModelRecognizerOptions options;
             options.track = track;
             options.track_radius_mm = track_radius_mm;
             options.coast_frames = coast_frames;
             return std::make_unique<SkeletonFitter>(std::move(models), config ? *config : MocapConfig{}, options);
           }),
           py::arg("models"), py::arg("config") = py::none(), py::arg("track") = true,
           py::arg("track_radius_mm") = ModelRecognizerOptions{}.track_radius_mm,
           py::arg("coast_frames") = ModelRecognizerOptions{}.coast_frames,
           "models: the actor's rigid models; config: its MocapConfig (default: all defaults).\n"
           "track / track_radius_mm / coast_frames: model tracking between frames (ModelRecognizer).")
      .def(
          "fit",
          [](SkeletonFitter& fitter, const py::object& points_mm, std::optional<uint64_t> frame_index) {
            std::vector<int32_t> rows;
            const std::vector<Vec3d> points = FinitePoints(points_mm, &rows);
            const uint64_t frame = frame_index ? *frame_index : fitter.last_frame_index() + 1;
            SkeletonFit fit;
            {
              py::gil_scoped_release release;
              fit = fitter.Fit(points, frame);
            }
            for (int32_t& p : fit.point_of_joint)
              if (p >= 0) p = rows[static_cast<size_t>(p)];
            return fit;
          },
          py::arg("points_mm"), py::arg("frame_index") = py::none(),
          "points_mm: (N, 3) unlabeled markers of one frame (rows with NaN are skipped; indices refer\n"
          "to the rows given). frame_index: orders frames for the history (default: the next one).")
      .def(
          "fit_trial",
          [](SkeletonFitter& fitter, const py::object& frames_mm) {
            auto frames = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(frames_mm);
            if (!frames || frames.ndim() != 3 || frames.shape(2) != 3) {
              throw py::value_error("frames_mm must be an (F, N, 3) array: F frames of N points in mm (NaN = gap)");
            }
            const auto num_frames = frames.shape(0), num_points = frames.shape(1);
            py::array_t<double> joints({num_frames, static_cast<py::ssize_t>(kNumJoints), py::ssize_t{3}});
            py::array_t<int32_t> labels({num_frames, static_cast<py::ssize_t>(kNumJoints)});
            py::array_t<uint8_t> status(num_frames);
            const auto num_models = static_cast<py::ssize_t>(fitter.models().size());
            py::array_t<bool> found({num_frames, num_models});
            py::array_t<double> rotations({num_frames, static_cast<py::ssize_t>(kNumJoints), py::ssize_t{3}, py::ssize_t{3}});
            auto out_rotations = rotations.mutable_unchecked<4>();
            auto out_found = found.mutable_unchecked<2>();
            auto in = frames.unchecked<3>();
            auto out_joints = joints.mutable_unchecked<3>();
            auto out_labels = labels.mutable_unchecked<2>();
            auto out_status = status.mutable_unchecked<1>();
            {
              py::gil_scoped_release release;
              std::vector<Vec3d> points;
              std::vector<int32_t> rows;
              const uint64_t first = fitter.last_frame_index() + 1;
              for (py::ssize_t f = 0; f < num_frames; ++f) {
                points.clear();
                rows.clear();
                for (py::ssize_t i = 0; i < num_points; ++i) {
                  const Vec3d p(in(f, i, 0), in(f, i, 1), in(f, i, 2));
                  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
                  points.push_back(p);
                  rows.push_back(static_cast<int32_t>(i));
                }
                const SkeletonFit& fit = fitter.Fit(points, first + static_cast<uint64_t>(f));
                out_status(f) = static_cast<uint8_t>(fit.status);
                for (py::ssize_t m = 0; m < num_models; ++m) out_found(f, m) = fitter.matches()[static_cast<size_t>(m)].found;
                for (size_t j = 0; j < kNumJoints; ++j) {
                  const auto p = fit.skeleton.Get(static_cast<Joint>(j));
                  for (int k = 0; k < 3; ++k) out_joints(f, static_cast<py::ssize_t>(j), k) = p ? (*p)[k] : std::nan("");
                  const int32_t point = fit.point_of_joint[j];
                  out_labels(f, static_cast<py::ssize_t>(j)) = point >= 0 ? rows[static_cast<size_t>(point)] : -1;
                  const bool known = fit.rotations.known[j];
                  for (int row = 0; row < 3; ++row)
                    for (int col = 0; col < 3; ++col)
                      out_rotations(f, static_cast<py::ssize_t>(j), row, col) =
                          known ? fit.rotations.world_from_joint[j][col][row] : std::nan("");
                }
              }
            }
            py::dict out;
            out["joints_mm"] = joints;
            out["point_of_joint"] = labels;
            out["status"] = status;
            out["models_found"] = found;
            out["rotations"] = rotations;
            return out;
          },
          py::arg("frames_mm"),
          "A whole trial: frames_mm (F, N, 3), NaN rows are gaps. Returns {'joints_mm': (F, 20, 3) NaN\n"
          "where unset, 'point_of_joint': (F, 20) row index or -1, 'status': (F,) 0 fitted, 1 no body\n"
          "model, 2 body tilted, 'models_found': (F, M) bool in the order of models, 'rotations': (F, 20, 3, 3)\n"
          "world_from_joint (NaN where unknown)}.")
      .def("set_config", &SkeletonFitter::SetConfig, py::arg("config"), "apply new parameters between frames")
      .def_property_readonly("config", &SkeletonFitter::config)
      .def_property_readonly("models", &SkeletonFitter::models)
      .def_property_readonly("matches", [](const SkeletonFitter& f) { return MatchesToDict(f.models(), f.matches()); },
                             "the models found in the last frame (as ModelRecognizer.recognize)")
      .def("reset", &SkeletonFitter::Reset, "forget the history (a new take)");

  py::class_<MultiActorFitter>(m, "MultiActorFitter",
                               "Several actors in one volume: one SkeletonFitter each; a point taken by one actor is\n"
                               "not offered to the others (the actors fitted last frame go first).")
      .def(py::init([](const py::dict& actors, bool track, double track_radius_mm, int coast_frames) {
             std::vector<ActorSpec> specs;
             for (const auto& [name, value] : actors) {
               const auto pair = value.cast<py::tuple>();
               if (pair.size() != 2) throw py::value_error("actors: give each actor as name: (models, config)");
               specs.push_back(ActorSpec{name.cast<std::string>(), pair[0].cast<std::vector<RigidModel>>(),
                                         pair[1].is_none() ? MocapConfig{} : pair[1].cast<MocapConfig>()});
             }
             ModelRecognizerOptions options;
             options.track = track;
             options.track_radius_mm = track_radius_mm;
             options.coast_frames = coast_frames;
             return std::make_unique<MultiActorFitter>(std::move(specs), options);
           }),
           py::arg("actors"), py::arg("track") = true, py::arg("track_radius_mm") = ModelRecognizerOptions{}.track_radius_mm,
           py::arg("coast_frames") = ModelRecognizerOptions{}.coast_frames,
           "actors: {name: (models, config)} in priority order for the first frame (config None: defaults).\n"
           "track / track_radius_mm / coast_frames: model tracking between frames, for every actor.")
      .def(
          "fit",
          [](MultiActorFitter& fitter, const py::object& points_mm, std::optional<uint64_t> frame_index) {
            std::vector<int32_t> rows;
            const std::vector<Vec3d> points = FinitePoints(points_mm, &rows);
            const uint64_t frame = frame_index ? *frame_index : fitter.last_frame_index() + 1;
            {
              py::gil_scoped_release release;
              fitter.Fit(points, frame);
            }
            py::dict out;
            for (size_t a = 0; a < fitter.size(); ++a) {
              SkeletonFit fit = fitter.fit(a);
              for (int32_t& p : fit.point_of_joint)
                if (p >= 0) p = rows[static_cast<size_t>(p)];
              for (int32_t& p : fit.wrist_band_partner)
                if (p >= 0) p = rows[static_cast<size_t>(p)];
              out[py::str(fitter.name(a))] = fit;
            }
            return out;
          },
          py::arg("points_mm"), py::arg("frame_index") = py::none(),
          "points_mm: (N, 3) unlabeled markers of one frame, every actor's (rows with NaN are skipped;\n"
          "indices refer to the rows given). Returns {actor name: SkeletonFit}.")
      .def_property_readonly("names",
                             [](const MultiActorFitter& f) {
                               std::vector<std::string> names;
                               for (size_t a = 0; a < f.size(); ++a) names.push_back(f.name(a));
                               return names;
                             })
      .def_property_readonly("problems", &MultiActorFitter::problems,
                             "models of different actors that recognition could confuse, in words (warnings)")
      .def_property_readonly("order",
                             [](const MultiActorFitter& f) {
                               std::vector<std::string> names;
                               for (const size_t a : f.order()) names.push_back(f.name(a));
                               return names;
                             },
                             "the order the actors were fitted in the last frame")
      .def(
          "matches",
          [](const MultiActorFitter& f, const std::string& name) {
            const int a = f.ActorIndex(name);
            if (a < 0) throw py::key_error("no actor '" + name + "'; the actors are MultiActorFitter.names");
            return MatchesToDict(f.fitter(static_cast<size_t>(a)).models(), f.matches(static_cast<size_t>(a)));
          },
          py::arg("name"), "the actor's models found in the last frame (point indices among the finite rows)")
      .def("reset", &MultiActorFitter::Reset, "forget every actor's history (a new take)");

  py::class_<SyntheticActor>(m, "SyntheticActor",
                             "An actor in the thesis' suit (cap, vest, limb markers) that stands, waves or walks.")
      .def(py::init([](std::array<double, 3> start_mm, double walk_speed_mm_s, double step_hz, double heading_deg) {
             return SyntheticActor(SyntheticActorOptions{Vec3d(start_mm[0], start_mm[1], start_mm[2]), walk_speed_mm_s,
                                                         step_hz, heading_deg});
           }),
           py::arg("start_mm") = std::array<double, 3>{-500.0, 0.0, 0.0}, py::arg("walk_speed_mm_s") = 700.0,
           py::arg("step_hz") = 0.9, py::arg("heading_deg") = 0.0)
      .def("models", &SyntheticActor::Models, "the cap ('head') and the vest ('vest')")
      .def("config", &SyntheticActor::Config, "a MocapConfig with this actor's distances")
      .def(
          "pose",
          [](const SyntheticActor& actor, const std::string& motion, double t_s) {
            ActorFrame frame;
            actor.Pose(MotionArg(motion), t_s, &frame);
            py::dict d;
            d["markers_mm"] = ToArray(frame.markers_mm);
            d["labels"] = frame.labels;
            d["truth_mm"] = PositionsArray(frame.truth);
            return d;
          },
          py::arg("motion"), py::arg("t_s"),
          "motion: 'standing', 'waving', 'walking' or 'tpose'. Returns {'markers_mm': (N, 3), 'labels': [str],\n"
          "'truth_mm': (20, 3) true joints, NaN where the suit has no marker}.");

  m.def(
      "teach_from_initial_pose",
      [](const py::object& points_mm, int cap_markers, double cap_radius_mm, double head_tolerance_mm,
         double vest_tolerance_mm, const std::string& actor) {
        const std::vector<Vec3d> points = ToVec3(points_mm, "points_mm");
        InitialPose pose;
        {
          py::gil_scoped_release release;
          pose = TeachFromInitialPose(points, InitialPoseOptions{cap_markers, cap_radius_mm, head_tolerance_mm,
                                                                 vest_tolerance_mm, actor});
        }
        py::dict labels;
        for (size_t j = 0; j < kNumJoints; ++j)
          if (pose.point_of_joint[j] >= 0) labels[py::str(std::string(JointName(static_cast<Joint>(j))))] = pose.point_of_joint[j];
        py::dict out;
        out["models"] = pose.models;
        out["config"] = pose.config;
        out["labels"] = labels;
        out["cap_points"] = pose.cap_points;
        out["vest_points"] = pose.vest_points;
        out["notes"] = pose.notes;
        return out;
      },
      py::arg("points_mm"), py::arg("cap_markers") = 4, py::arg("cap_radius_mm") = 200.0,
      py::arg("head_tolerance_mm") = 4.0, py::arg("vest_tolerance_mm") = 6.0, py::arg("actor") = "actor",
      "The initial pose: one frame of unlabeled markers of the actor in a T-pose (world Z up). Finds\n"
      "the cap, vest and limb markers, teaches 'head' and 'vest' and measures the limb distances.\n"
      "Returns {'models', 'config', 'labels' {joint: point}, 'cap_points', 'vest_points', 'notes'}.");

  std::vector<std::string> names;
  for (size_t i = 0; i < kNumJoints; ++i) names.emplace_back(JointName(static_cast<Joint>(i)));
  m.attr("JOINT_NAMES") = names;  // the 20 H-Anim joints, in skeleton order
  py::list parents;
  for (size_t i = 0; i < kNumJoints; ++i) {
    const auto parent = ParentOf(static_cast<Joint>(i));
    parents.append(parent ? py::object(py::str(std::string(JointName(*parent)))) : py::none());
  }
  m.attr("JOINT_PARENTS") = parents;  // H-Anim parent of each joint (None for humanoidroot)
}

}  // namespace irmocap::bindings
