/* manifest.h - DATASET/manifest.json: what was measured, how, and checksums
 *
 * The schema is documented in docs/formats.md ("manifest.json"). In short:
 *
 *   { "format": "ogm-dataset", "format_version": 2,
 *     "software": {"name": "ogm", "version": "...", "build": "..."},
 *     "created": "2026-12-15T01:30:00Z",      ISO 8601 UTC
 *     "sample": "silk-red",                   free text, optional
 *     "rig": {...}, "camera": {...}, "plan": {...},   free-form objects
 *     "captures": [ one object per (pass, light direction), see
 *                   struct manifest_entry ] }
 *
 * Free-form sections (rig, camera, plan and any other top-level key this
 * version does not know) are kept as jansson values and written back
 * unchanged, so a newer file survives a read/modify/write by an older
 * program. The "captures" entries are validated field by field on read:
 * a wrong type, a missing required field or a bad checksum string is an
 * OGM_ERR_FORMAT with a message naming the entry and field; malformed JSON
 * is OGM_ERR_PARSE with line and column.
 *
 * Errors: every function that can fail takes `char *msg, size_t len` last,
 * returns OGM_OK or a negative enum ogm_err and on failure leaves the
 * message in msg (len bytes; msg NULL or len 0: no text).
 */
#ifndef OGM_MANIFEST_H
#define OGM_MANIFEST_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>

#define MANIFEST_FORMAT "ogm-dataset"
/* Written: 2 (kept brackets may be listed in a capture's files, images
 * carry ogm: attributes and their ROI's data window). Read: 1 and 2 --
 * a version-1 dataset is a version-2 one without those, so it reads as
 * it is (its images' old attribute names are read by no command). */
#define MANIFEST_VERSION 2
#define MANIFEST_VERSION_MIN 1
#define MANIFEST_AXES 5           /* axis ids of ogm_msg.h: 0..4 */
#define MANIFEST_MAX_EXPOSURES 32 /* per bracket */
#define MANIFEST_MAX_FILES 8      /* files per capture entry */
#define MANIFEST_PASS_LEN 32
#define MANIFEST_PATH_LEN 256

/* A file written for a capture, relative to the dataset directory. */
struct manifest_file {
	char path[MANIFEST_PATH_LEN]; /* e.g. "hdr/sample/t015_p180.exr" */
	char sha256[65];              /* lowercase hex of the file's SHA-256 */
	int64_t size; /* bytes; -1 unknown (a dataset from before sizes) */
};

/* A dark frame (the mean of the plan's dark frames at one exposure, the
 * shutter closed), top-level "dark_frames" of the manifest. */
struct manifest_dark {
	double exposure_s; /* > 0 */
	struct manifest_file file;
};

/* One light direction of one pass. */
struct manifest_entry {
	char pass[MANIFEST_PASS_LEN]; /* "sample", "crossed", "white", ... */
	double theta_deg, phi_deg;    /* requested light direction */
	int has_positions;            /* position_steps valid */
	int32_t position_steps[MANIFEST_AXES];     /* reached, per axis */
	int nexposures;                            /* used bracket length */
	double exposure_s[MANIFEST_MAX_EXPOSURES]; /* actually used, s */
	int64_t rig_time_us_start;  /* rig clock at the first exposure */
	int64_t rig_time_us_end;    /* rig clock after the last one */
	char utc[32];               /* wall clock at start, ISO 8601 */
	double light_polarizer_deg; /* axis 4 angle (NaN: no polarizer) */
	int analyzer_in;            /* camera polarizer in the beam */
	double analyzer_deg;        /* its angle when in */
	int nfiles;
	struct manifest_file files[MANIFEST_MAX_FILES];
};

struct manifest;
struct ogm_digest; /* common/digest.h */

/* An empty manifest with format, version, software and "created" = now.
 * NULL if out of memory. Free with manifest_free. */
struct manifest *manifest_new(void);
void manifest_free(struct manifest *m);

/* Parses SIZE bytes of JSON (need not be NUL-terminated) into *out (caller
 * frees). Used by manifest_read and the fuzz target. */
int manifest_parse(const char *buf, size_t size, struct manifest **out,
                   char *msg, size_t len);
int manifest_read(const char *path, struct manifest **out, char *msg,
                  size_t len);
/* Writes atomically (temp + fsync + rename), keys sorted, 2-space indent. */
int manifest_write(const struct manifest *m, const char *path, char *msg,
                   size_t len);
/* The text manifest_write would write (malloc'ed, caller frees), or
 * NULL if out of memory. */
char *manifest_dumps(const struct manifest *m);

/* Free-form top-level sections ("rig", "camera", "plan", ...). set steals
 * the reference to VALUE (also on failure); get returns a borrowed
 * reference valid until the section is replaced or m freed, or NULL.
 * Reserved names (format, format_version, software, captures) are
 * OGM_ERR_INVAL. A string such as "sample" is a section too. */
int manifest_set(struct manifest *m, const char *name, json_t *value, char *msg,
                 size_t len);
json_t *manifest_get(const struct manifest *m, const char *name);
/* Software version that wrote the file, e.g. "0.1.0 (build 8917246)",
 * formatted into buf (len bytes); returns buf. */
const char *manifest_software(const struct manifest *m, char *buf, size_t len);

/* Adds a capture entry, or replaces the one with the same pass and
 * direction (a resumed capture re-measures a direction). Validates it
 * (pass non-empty, counts in range, sha256 64 hex digits). */
int manifest_put(struct manifest *m, const struct manifest_entry *e, char *msg,
                 size_t len);
int manifest_count(const struct manifest *m);

/* Records the dark frame of d->exposure_s (replacing one of the same
 * exposure). OGM_ERR_FORMAT for a bad record, OGM_ERR_OVERFLOW beyond
 * MANIFEST_MAX_EXPOSURES. manifest_find_file and manifest_verify cover
 * dark frames too. */
int manifest_put_dark(struct manifest *m, const struct manifest_dark *d,
                      char *msg, size_t len);
int manifest_dark_count(const struct manifest *m);
/* Dark frame i (0 <= i < count), owned by m; NULL out of range. */
const struct manifest_dark *manifest_dark_at(const struct manifest *m, int i);
/* The camera profile the capture merged with, copied into the dataset
 * at REL (top-level "camera_profile": path, SHA-256 and size computed now
 * from DIR/REL), replacing an earlier record. manifest_find_file and
 * manifest_verify cover it. manifest_profile: the record, or NULL for a
 * capture without a profile. */
int manifest_set_profile(struct manifest *m, const char *dir, const char *rel,
                         char *msg, size_t len);
const struct manifest_file *manifest_profile(const struct manifest *m);
/* The capture divided its HDR images by the profile's PRNU map (plan key
 * camera.flat_field): "camera_profile" gets "flat_field": true and "maps",
 * the records of the two map files (dataset-relative; their checksums are
 * verified like the profile's). manifest_flat_field: 1 when recorded. */
int manifest_set_flat_field(struct manifest *m, const char *dir,
                            const char *dark_rel, const char *prnu_rel,
                            char *msg, size_t len);
int manifest_flat_field(const struct manifest *m);
/* Its map i (0 dark, 1 PRNU), or NULL. */
const struct manifest_file *manifest_flat_field_map(const struct manifest *m,
                                                    int i);
/* Entry i (0 <= i < count), owned by m, valid until the next put/free. */
const struct manifest_entry *manifest_at(const struct manifest *m, int i);
/* The entry for (pass, theta, phi) (directions compared to 1e-6 deg), or
 * NULL. */
const struct manifest_entry *manifest_find(const struct manifest *m,
                                           const char *pass, double theta_deg,
                                           double phi_deg);

/* The record of the file at REL (dataset-relative, as stored), or NULL. */
const struct manifest_file *manifest_find_file(const struct manifest *m,
                                               const char *rel);

/* How far above a directory a dataset's manifest.json is looked for: a
 * pass's files lie two levels down ("reflectance/sample/"). */
#define MANIFEST_SEARCH_UP 3
/* The manifest of the dataset that holds directory DIR: the nearest of DIR
 * and its ancestors (up to MANIFEST_SEARCH_UP levels) with a
 * manifest.json, read into *out (NULL when DIR lies in no dataset). ROOT
 * gets that dataset's directory (symlinks and ".." resolved), REL DIR's
 * path below it ("" for ROOT itself). */
int manifest_read_enclosing(const char *dir, struct manifest **out, char *root,
                            size_t rootlen, char *rel, size_t rellen, char *msg,
                            size_t len);

/* A check (common/digest.h) of the file PATH against the record of the
 * capture dataset that holds it (manifest_read_enclosing of its directory), or
 * *out = NULL when PATH lies in no dataset. A file inside a dataset whose
 * manifest does not record it is OGM_ERR_CRC. Caller frees the check. */
int manifest_check_new(const char *path, struct ogm_digest **out, char *msg,
                       size_t len);

/* Clears e to an entry with no polarizer (light_polarizer_deg = NaN) and
 * files of unknown size. */
void manifest_entry_init(struct manifest_entry *e);
/* Adds a file to e with its checksum and size computed now from DIR/REL
 * (REL is stored). OGM_ERR_OVERFLOW when e already has
 * MANIFEST_MAX_FILES. */
int manifest_entry_add_file(struct manifest_entry *e, const char *dir,
                            const char *rel, char *msg, size_t len);

/* Checks one file of an entry under DIR: OGM_ERR_NOT_FOUND when it is
 * missing or not a regular file, OGM_ERR_CRC for a mismatch of its known
 * size or its checksum (the message names the file). */
int manifest_verify_file(const struct manifest_file *f, const char *dir,
                         char *msg, size_t len);
/* manifest_verify_file for every file, stopping at the first problem. */
int manifest_verify(const struct manifest *m, const char *dir, char *msg,
                    size_t len);

/* Writes any JSON value atomically (temp + fsync + rename), sorted keys,
 * 2-space indent, doubles with 17 significant digits (exact round trip).
 * Used for summary.json and the analysis outputs too. */
int manifest_json_write(const json_t *root, const char *path, char *msg,
                        size_t len);

#endif /* OGM_MANIFEST_H */
