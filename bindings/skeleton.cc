#include "common.h"
#include "irmocap/skeleton/mocap_config.h"
#include "irmocap/skeleton/skeleton.h"

namespace irmocap::bindings {

void BindSkeleton(py::module_& m) {
  py::class_<LimbDistances>(m, "LimbDistances", "Marker distances along one side's limbs (mm).")
      .def(py::init<>())
      .def_readwrite("shoulder_elbow_mm", &LimbDistances::shoulder_elbow_mm)
      .def_readwrite("elbow_wrist_mm", &LimbDistances::elbow_wrist_mm)
      .def_readwrite("hip_knee_mm", &LimbDistances::hip_knee_mm)
      .def_readwrite("knee_ankle_mm", &LimbDistances::knee_ankle_mm)
      .def_readwrite("ankle_foot_mm", &LimbDistances::ankle_foot_mm);

  py::class_<MaxStep>(m, "MaxStep", "Largest plausible movement per frame of each joint class (mm).")
      .def(py::init<>())
      .def_readwrite("head_mm", &MaxStep::head_mm)
      .def_readwrite("body_mm", &MaxStep::body_mm)
      .def_readwrite("elbow_mm", &MaxStep::elbow_mm)
      .def_readwrite("wrist_mm", &MaxStep::wrist_mm)
      .def_readwrite("knee_mm", &MaxStep::knee_mm)
      .def_readwrite("ankle_mm", &MaxStep::ankle_mm)
      .def_readwrite("foot_mm", &MaxStep::foot_mm);

  auto vec3 = [](Vec3d MocapConfig::*member) {
    return py::cpp_function([member](const MocapConfig& c) { return std::array<double, 3>{(c.*member).x, (c.*member).y, (c.*member).z}; });
  };
  auto set_vec3 = [](Vec3d MocapConfig::*member, const char* name) {
    return py::cpp_function([member, name](MocapConfig& c, const py::object& v) { c.*member = ToVec3Single(v, name); });
  };
  py::class_<MocapConfig>(m, "MocapConfig", "The actor configuration of the MoCap module (.mocap, SYSTEM.md §6).")
      .def(py::init<>(), "all defaults")
      .def_static("load", &MocapConfig::Load, py::arg("path"), "read a .mocap file; FileError names the key")
      .def("save", &MocapConfig::Save, py::arg("path"), "write atomically (ValueError if invalid)")
      .def("to_toml", &MocapConfig::ToToml)
      .def("listing", &MocapConfig::Listing, "every parameter, one per line (view/print all parameters)")
      .def("validate", &MocapConfig::Validate, "the first problem as a message, or None")
      .def_readwrite("actor", &MocapConfig::actor)
      .def_property("head_offset_mm", vec3(&MocapConfig::head_offset_mm), set_vec3(&MocapConfig::head_offset_mm, "head_offset_mm"))
      .def_property("head_rotation_deg", vec3(&MocapConfig::head_rotation_deg),
                    set_vec3(&MocapConfig::head_rotation_deg, "head_rotation_deg"))
      .def_property("root_offset_mm", vec3(&MocapConfig::root_offset_mm), set_vec3(&MocapConfig::root_offset_mm, "root_offset_mm"))
      .def_readwrite("vt10_fraction", &MocapConfig::vt10_fraction)
      .def_readwrite("vl15_fraction", &MocapConfig::vl15_fraction)
      .def_readwrite("spine_curve_mm", &MocapConfig::spine_curve_mm)
      .def_readwrite("left", &MocapConfig::left)
      .def_readwrite("right", &MocapConfig::right)
      .def_readwrite("arm_accuracy_mm", &MocapConfig::arm_accuracy_mm)
      .def_readwrite("leg_accuracy_mm", &MocapConfig::leg_accuracy_mm)
      .def_readwrite("vest_filter_radius_mm", &MocapConfig::vest_filter_radius_mm)
      .def_readwrite("history_depth", &MocapConfig::history_depth)
      .def_readwrite("history_factor", &MocapConfig::history_factor)
      .def_readwrite("max_step", &MocapConfig::max_step)
      .def_readwrite("ik_enabled", &MocapConfig::ik_enabled)
      .def_readwrite("tilt_max_deg", &MocapConfig::tilt_max_deg);

  std::vector<std::string> names;
  for (size_t i = 0; i < kNumJoints; ++i) names.emplace_back(JointName(static_cast<Joint>(i)));
  m.attr("JOINT_NAMES") = names;  // the 20 H-Anim joints, in skeleton order
}

}  // namespace irmocap::bindings
