"""Who is who in a lab's trial: which of its physical markers are the subject's (the actor fitted as
a skeleton) and which are props (a hockey stick, a puck), told from the file's own naming.

Vicon Nexus lists every labelled object of a trial in the C3D's SUBJECTS group: people and props
alike ("Subject 8", "Stick", "Puck"). With SUBJECTS:USES_PREFIXES its labels carry the subject's
prefix ("Reed:LASI", "Stick:1"); without, the prop's markers are named after it ("Stick 1",
"Puck") and the person's are the marker set's ("LASI"). A subject whose markers are mostly those of
a known marker set is a person; any other named subject is a prop. A file without SUBJECTS (a TRC,
a C3D of another maker, irmocap's own export whose labels carry the actor's model names:
"head:front_left") names no props: all its markers are the person's. Model outputs (read_c3d's
point_kinds) are neither: the caller leaves them out first.

>>> owners = split_subjects(data["labels"], data["point_kinds"], data["subjects"], known_marker_labels())
>>> owners.actor, owners.props
('Subject 8', {'Stick': [39, 40, 41, 42, 43, 44], 'Puck': [45]})
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import _core


@dataclass
class TrialOwners:
    actor: str                   # the person's name as the file gives it ("" when it names none)
    actor_columns: list[int]     # the person's physical markers (and unnamed ones: "*12"), file order
    props: dict[str, list[int]] = field(default_factory=dict)  # prop name -> its markers' columns
    marker_names: list[str] = field(default_factory=list)      # per column: the label without its prefix
    other_people: list[str] = field(default_factory=list)      # further persons, fed with the actor


def known_marker_labels() -> set[str]:
    """Every label of the built-in marker sets (required and extra markers): a person's markers."""
    return {label for name in _core.builtin_marker_set_names() for label in _core.MarkerSet.builtin(name).markers}


def split_label(label: str) -> tuple[str, str]:
    """("Reed", "LASI") for "Reed:LASI"; ("", "LASI") without a prefix."""
    prefix, colon, name = label.rpartition(":")
    return (prefix.strip(), name.strip()) if colon else ("", label.strip())


def named_after(name: str, subject: str) -> bool:
    """"Stick 1", "Stick_2", "Stick3" and "Stick" are named after the subject "Stick"."""
    if not subject or not name.lower().startswith(subject.lower()):
        return False
    rest = name[len(subject):]
    return rest == "" or not rest[0].isalpha()


def split_subjects(labels: list[str], point_kinds: list[str], subjects: list[dict],
                   known_markers: set[str]) -> TrialOwners:
    """The owner of each physical marker (point_kinds 'marker'): the person or a prop.

    subjects: read_c3d's [{'name', 'label_prefix'}] (empty for a TRC or a file without SUBJECTS).
    known_markers: the labels a person's marker set uses (known_marker_labels())."""
    names = [split_label(label)[1] for label in labels]
    owner_of: dict[int, str] = {}  # column -> subject ("" = unassigned: the person's by default)
    by_prefix = {s["label_prefix"].rstrip(":").strip(): s["name"] for s in subjects if s["label_prefix"].strip()}
    subject_names = [s["name"] for s in subjects]
    for column, (label, kind) in enumerate(zip(labels, point_kinds)):
        if kind != "marker":
            continue
        prefix, name = split_label(label)
        if name.startswith("*"):
            owner_of[column] = ""  # an unlabelled trajectory ("*196"): a marker of no known owner
        elif prefix:
            # Vicon: the prefix is the subject's name; a prefix SUBJECTS does not name is no subject.
            owner_of[column] = by_prefix.get(prefix, prefix if prefix in subject_names else "")
        else:
            # Without prefixes a prop's markers are named after it; the longest name wins ("Stick
            # tip" over "Stick").
            matches = [s for s in subject_names if named_after(name, s) and name not in known_markers]
            owner_of[column] = max(matches, key=len) if matches else ""
    columns_of: dict[str, list[int]] = {}
    for column, owner in owner_of.items():
        columns_of.setdefault(owner, []).append(column)
    people, props = [], {}
    for owner, columns in columns_of.items():
        if owner == "":
            continue
        known = sum(names[c] in known_markers for c in columns)
        if 2 * known > len(columns):
            people.append(owner)
        else:
            props[owner] = columns
    # The person: the named subject with the most markers, else the one subject that is no prop.
    people.sort(key=lambda p: -len(columns_of[p]))
    unnamed = [s for s in subject_names if s not in props and s not in columns_of]
    actor = people[0] if people else (unnamed[0] if len(unnamed) == 1 else "")
    actor_columns = sorted(c for owner, cs in columns_of.items() if owner not in props for c in cs)
    return TrialOwners(actor, actor_columns, props, names, people[1:])
