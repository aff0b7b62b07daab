/* yamldoc.h - YAML configuration files with line numbers in every error
 *
 * A thin layer over libyaml's document API for the rig configuration
 * (rig.c) and plan files (plan.c): load a whole file, look keys up in
 * mappings, convert scalars with type checks, and report every problem as
 * "FILE:LINE: message" through log_error(), since a lab scientist edits
 * these files by hand and must find the line at once.
 */
#ifndef OGM_YAMLDOC_H
#define OGM_YAMLDOC_H

#include <stddef.h>
#include <yaml.h>

struct yamldoc;

/* Parse path. Malformed YAML is OGM_ERR_PARSE with file:line logged;
 * OGM_ERR_NOT_FOUND when the file cannot be opened. The caller owns *out. */
int yamldoc_load(const char *path, struct yamldoc **out);
void yamldoc_free(struct yamldoc *d);
/* The root node; NULL for an empty file. */
yaml_node_t *yamldoc_root(struct yamldoc *d);

/* Log "FILE:LINE: <fmt>" for node (line 0 when node is NULL). */
void yamldoc_error(const struct yamldoc *d, const yaml_node_t *node,
                   const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* 1 if node is a mapping, else logs "<what> must be a mapping" and 0. */
int yamldoc_is_map(const struct yamldoc *d, const yaml_node_t *node,
                   const char *what);
/* Every key of map must be in known (NULL-terminated); each stranger is
 * logged with its line. Returns OGM_OK or OGM_ERR_PARSE. */
int yamldoc_check_keys(const struct yamldoc *d, const yaml_node_t *map,
                       const char *what, const char *const *known);
/* Value of key in map, NULL when absent. */
yaml_node_t *yamldoc_get(struct yamldoc *d, const yaml_node_t *map,
                         const char *key);
/* Pairs of a mapping node: count, and pair i (key and value nodes). */
size_t yamldoc_map_len(const yaml_node_t *map);
void yamldoc_map_pair(struct yamldoc *d, const yaml_node_t *map, size_t i,
                      yaml_node_t **key, yaml_node_t **value);
/* Items of a sequence node: count, and item i. */
size_t yamldoc_seq_len(const yaml_node_t *seq);
yaml_node_t *yamldoc_seq_item(struct yamldoc *d, const yaml_node_t *seq,
                              size_t i);

/* Scalar conversions; each logs "FILE:LINE: <what>: ..." and returns
 * OGM_ERR_PARSE on a wrong type, OGM_ERR_RANGE outside [min, max]. */
int yamldoc_double(const struct yamldoc *d, const yaml_node_t *n,
                   const char *what, double min, double max, double *out);
int yamldoc_long(const struct yamldoc *d, const yaml_node_t *n,
                 const char *what, long min, long max, long *out);
int yamldoc_bool(const struct yamldoc *d, const yaml_node_t *n,
                 const char *what, int *out);
/* Copies a scalar string into out[cap] (too long is OGM_ERR_RANGE). */
int yamldoc_string(const struct yamldoc *d, const yaml_node_t *n,
                   const char *what, char *out, size_t cap);
/* Exposure time: a number of seconds, or a fraction "1/400"; > 0. */
int yamldoc_seconds(const struct yamldoc *d, const yaml_node_t *n,
                    const char *what, double *out);
/* Line of a node (1-based), 0 for NULL. */
unsigned yamldoc_line(const yaml_node_t *n);

#endif /* OGM_YAMLDOC_H */
