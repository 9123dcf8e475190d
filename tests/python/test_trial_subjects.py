"""Issue 20, item 4: a lab trial's physical markers told from its model outputs, and its subject
told from its props, on C3D files ezc3d (a writer none of us wrote) builds the way Vicon Nexus
writes them: with subject prefixes ("Ann:LASI"), without ("Stick 1"), and without a SUBJECTS group."""

from __future__ import annotations

import numpy as np
import pytest

import irmocap
from irmocap.trial_subjects import known_marker_labels, split_subjects

ezc3d = pytest.importorskip("ezc3d")


def vicon_c3d(path, labels: list[str], subjects: list[tuple[str, str]] | None, lists: dict[str, list[str]]) -> dict:
    """A 2-frame C3D of `labels` with POINT:<list> parameters (ANGLES, MODELED_MARKERS, ...) and a
    SUBJECTS group of (name, label prefix); read back by our reader."""
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    points = np.ones((4, len(labels), 2))
    points[:3] = np.arange(len(labels))[None, :, None] * 100.0 + 1.0
    c3d["data"]["points"] = points
    for name, values in lists.items():
        c3d.add_parameter("POINT", name, values)
    if subjects is not None:
        c3d.add_parameter("SUBJECTS", "USED", [len(subjects)])
        c3d.add_parameter("SUBJECTS", "NAMES", [name for name, _ in subjects])
        c3d.add_parameter("SUBJECTS", "LABEL_PREFIXES", [prefix for _, prefix in subjects])
        c3d.add_parameter("SUBJECTS", "USES_PREFIXES", [int(any(prefix for _, prefix in subjects))])
    c3d.write(str(path))
    return irmocap.read_c3d(path)


def owners(data: dict):
    return split_subjects(data["labels"], data["point_kinds"], data["subjects"], known_marker_labels())


def test_prefixed_labels_name_the_subject_and_the_props_and_the_lists_name_the_outputs(tmp_path) -> None:
    labels = ["Ann:LASI", "Ann:RASI", "Ann:LKNE", "Ann:LHipAngles", "Ann:HEDO", "Ann:CentreOfMass",
              "Ann:LKneeVirtual", "Ann:knee flexion", "Wand:1", "Wand:2", "Wand:3", "Ball:Ball1", "Ann:LTOE"]
    data = vicon_c3d(tmp_path / "prefixed.c3d", labels, [("Ann", "Ann:"), ("Wand", "Wand:"), ("Ball", "Ball:")],
                     {"ANGLES": ["Ann:knee flexion"], "MODELED_MARKERS": ["Ann:LKneeVirtual"],
                      "TYPE_GROUPS": ["ANGLES", "ANGLE"]})
    kinds = dict(zip(data["labels"], data["point_kinds"]))
    # The file's lists (prefixed as Nexus writes them) and Plug-in-Gait's names, prefix or not.
    assert kinds["Ann:knee flexion"] == "angle" and kinds["Ann:LKneeVirtual"] == "model output"
    assert kinds["Ann:LHipAngles"] == "angle" and kinds["Ann:HEDO"] == "segment"
    assert kinds["Ann:CentreOfMass"] == "centre of mass"
    assert [k for k in data["point_kinds"] if k == "marker"] == ["marker"] * 8
    assert data["subjects"] == [{"name": "Ann", "label_prefix": "Ann:"}, {"name": "Wand", "label_prefix": "Wand:"},
                                {"name": "Ball", "label_prefix": "Ball:"}]
    split = owners(data)
    assert split.actor == "Ann" and split.actor_columns == [0, 1, 2, 12]
    assert split.props == {"Wand": [8, 9, 10], "Ball": [11]}
    assert split.marker_names[8] == "1" and split.marker_names[11] == "Ball1"


def test_without_prefixes_the_props_markers_are_named_after_them(tmp_path) -> None:
    """hockey_ti003's layout: SUBJECTS names the person and two props, every prefix empty."""
    labels = ["LASI", "RASI", "LKNE", "Stick 1", "Stick 2", "Stick 3", "Puck", "TRXO", "LKneeMoment",
              "CentreOfMassFloor", "LTOE"]
    data = vicon_c3d(tmp_path / "plain.c3d", labels, [("Subject 8", ""), ("Stick", ""), ("Puck", "")],
                     {"MOMENTS": ["LKneeMoment"]})
    assert data["point_kinds"][7:10] == ["segment", "moment", "centre of mass"]
    split = owners(data)
    assert split.actor == "Subject 8" and split.actor_columns == [0, 1, 2, 10]
    assert split.props == {"Stick": [3, 4, 5], "Puck": [6]}


def test_a_file_without_subjects_names_no_props(tmp_path) -> None:
    """No SUBJECTS group (irmocap's own export prefixes labels with the actor's model names,
    "head:front_left"): every marker is the person's, an unlabelled trajectory ("*12") too."""
    labels = ["LASI", "RASI", "head:front_left", "head:back", "vest:c7", "*12", "T6", "Stick 1"]
    data = vicon_c3d(tmp_path / "bare.c3d", labels, None, {})
    assert data["subjects"] == []
    split = owners(data)
    assert split.actor == "" and split.props == {}
    assert split.actor_columns == list(range(8))


def test_a_prefix_the_subjects_do_not_name_stays_with_the_person(tmp_path) -> None:
    labels = ["Reed:LASI", "Reed:RASI", "Reed:LKNE", "head:front_left", "Stick:1", "Stick:2", "Stick:3"]
    data = vicon_c3d(tmp_path / "extra.c3d", labels, [("Reed", "Reed:"), ("Stick", "Stick:")], {})
    split = owners(data)
    assert split.actor == "Reed" and split.actor_columns == [0, 1, 2, 3] and split.props == {"Stick": [4, 5, 6]}
