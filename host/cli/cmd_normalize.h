/* cmd_normalize.h - `ogm normalize` (cmd_normalize.c) */
#ifndef OGM_CMD_NORMALIZE_H
#define OGM_CMD_NORMALIZE_H

/* `ogm normalize`: sample HDR + white HDR -> reflectance factor EXR. */
int cmd_normalize(int argc, char **argv);

#endif /* OGM_CMD_NORMALIZE_H */
