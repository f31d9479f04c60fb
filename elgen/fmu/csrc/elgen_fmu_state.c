/*
 * elgen FMU state: the instance's state as bytes, for fmi2GetFMUstate / fmi3GetFMUState (a snapshot holds
 * the serialised bytes), the serialisation functions and their inverse (hand-written, shipped with elgen).
 * Included by the FMU's unity file after the model.
 *
 * Layout: a header (magic, format version, the FMU's GUID, payload size, FNV-1a checksum of the payload),
 * then the mode, the times, every variable's value, and the model's part (model_state_save: the controller
 * struct, or the stepper's bytes of elgen_stepper_save). Restoring checks the header, the size and the
 * checksum before anything changes (a foreign or corrupted buffer is an error and leaves the instance as it
 * was), then sets the values and lets the model rebuild itself from the restored parameters and load its
 * part, so a run continued from a restored state is bit for bit the run continued from the saved one.
 */
#define FMU_STATE_FORMAT 1u

typedef struct {
  char magic[16];
  unsigned int format, kind;
  unsigned long long payload, checksum;
  char guid[48];
} fmu_state_header;

typedef struct {
  int mode, stop_defined, interface, pad;
  double time, start, stop;
} fmu_state_fixed;

/* an in-memory snapshot (the FMI FMUstate handle) */
typedef struct {
  char magic[16];
  size_t size;
  unsigned char* bytes;
} fmu_snapshot;

static const char fmu_state_magic[16] = "elgen FMU state";
static const char fmu_snapshot_magic[16] = "elgen snapshot!";

static unsigned long long fmu_fnv1a(const unsigned char* p, size_t n) {
  unsigned long long h = 1469598103934665603ULL;
  for (size_t k = 0; k < n; ++k) { h ^= p[k]; h *= 1099511628211ULL; }
  return h;
}

static size_t fmu_values_size(void) {
  return sizeof(fmu_state_fixed) + sizeof(double) * (size_t)ELGEN_FMU_NR + sizeof(long long) * (size_t)ELGEN_FMU_NI +
         sizeof(int) * (size_t)ELGEN_FMU_NB;
}

static size_t fmu_state_size(const fmu_t* s) {
  return sizeof(fmu_state_header) + fmu_values_size() + model_state_size(s);
}

/* serialise s into buf (fmu_state_size(s) bytes); 0 on success */
static int fmu_state_write(const fmu_t* s, unsigned char* buf, size_t size) {
  const size_t need = fmu_state_size(s);
  if (size < need) {
    fmu_error(s, "the buffer holds %zu bytes, the FMU state needs %zu", size, need);
    return 1;
  }
  fmu_state_header h;
  fmu_state_fixed f;
  memset(&h, 0, sizeof h);
  memset(&f, 0, sizeof f);
  unsigned char* p = buf + sizeof h;
  f.mode = s->mode; f.stop_defined = s->stop_defined; f.interface = s->interface;
  f.time = s->time; f.start = s->start; f.stop = s->stop;
  memcpy(p, &f, sizeof f); p += sizeof f;
  memcpy(p, s->r, sizeof(double) * (size_t)ELGEN_FMU_NR); p += sizeof(double) * (size_t)ELGEN_FMU_NR;
  memcpy(p, s->ints, sizeof(long long) * (size_t)ELGEN_FMU_NI); p += sizeof(long long) * (size_t)ELGEN_FMU_NI;
  memcpy(p, s->bools, sizeof(int) * (size_t)ELGEN_FMU_NB); p += sizeof(int) * (size_t)ELGEN_FMU_NB;
  if (model_state_save(s, p, need - (size_t)(p - buf)) != 0) return 1;
  memcpy(h.magic, fmu_state_magic, sizeof h.magic);
  h.format = FMU_STATE_FORMAT;
  h.kind = (unsigned)(ELGEN_FMU_KIND * 2 + ELGEN_FMU_INTERFACE);
  h.payload = (unsigned long long)(need - sizeof h);
  h.checksum = fmu_fnv1a(buf + sizeof h, need - sizeof h);
  snprintf(h.guid, sizeof h.guid, "%s", ELGEN_FMU_GUID);
  memcpy(buf, &h, sizeof h);
  return 0;
}

/* the header of buf is this FMU's and intact? (nothing changes) */
static int fmu_state_check(const fmu_t* s, const unsigned char* buf, size_t size) {
  fmu_state_header h;
  char guid[48];
  if (!buf || size < sizeof h + fmu_values_size()) {
    fmu_error(s, "an FMU state of %zu bytes is too short", size);
    return 1;
  }
  memcpy(&h, buf, sizeof h);
  memset(guid, 0, sizeof guid);
  snprintf(guid, sizeof guid, "%s", ELGEN_FMU_GUID);
  if (memcmp(h.magic, fmu_state_magic, sizeof h.magic) != 0 || h.format != FMU_STATE_FORMAT) {
    fmu_error(s, "these bytes are not an elgen FMU state");
    return 1;
  }
  if (memcmp(h.guid, guid, sizeof guid) != 0 || h.kind != (unsigned)(ELGEN_FMU_KIND * 2 + ELGEN_FMU_INTERFACE)) {
    h.guid[sizeof h.guid - 1] = 0;
    for (size_t k = 0; h.guid[k]; ++k)              /* printable ASCII only in the message */
      if (h.guid[k] < 0x20 || h.guid[k] > 0x7e) h.guid[k] = '?';
    fmu_error(s, "this FMU state belongs to another FMU (GUID %s, this one is %s)", h.guid, ELGEN_FMU_GUID);
    return 1;
  }
  if (h.payload != (unsigned long long)(size - sizeof h) || fmu_fnv1a(buf + sizeof h, size - sizeof h) != h.checksum) {
    fmu_error(s, "the FMU state is corrupted (size or checksum does not match)");
    return 1;
  }
  return 0;
}

/* restore s from buf: 0 on success; 1: refused, s unchanged; 2: failed while restoring (s in the error state) */
static int fmu_state_read(fmu_t* s, const unsigned char* buf, size_t size) {
  if (fmu_state_check(s, buf, size) != 0) return 1;
  fmu_state_fixed f;
  const unsigned char* p = buf + sizeof(fmu_state_header);
  memcpy(&f, p, sizeof f); p += sizeof f;
  if (f.mode < MODE_INSTANTIATED || f.mode > MODE_ERROR || f.interface != ELGEN_FMU_INTERFACE) {
    fmu_error(s, "the FMU state holds an unknown mode %d", f.mode);
    return 1;
  }
  s->mode = f.mode; s->stop_defined = f.stop_defined;
  s->time = f.time; s->start = f.start; s->stop = f.stop;
  memcpy(s->r, p, sizeof(double) * (size_t)ELGEN_FMU_NR); p += sizeof(double) * (size_t)ELGEN_FMU_NR;
  memcpy(s->ints, p, sizeof(long long) * (size_t)ELGEN_FMU_NI); p += sizeof(long long) * (size_t)ELGEN_FMU_NI;
  memcpy(s->bools, p, sizeof(int) * (size_t)ELGEN_FMU_NB); p += sizeof(int) * (size_t)ELGEN_FMU_NB;
  if (model_state_load(s, p, size - (size_t)(p - buf)) != 0 ||
      (!s->model && (s->mode == MODE_STEP || s->mode == MODE_EVENT || s->mode == MODE_CONTINUOUS))) {
    if (!s->model) fmu_error(s, "the FMU state has a running mode but no model");
    model_free(s);
    s->mode = MODE_ERROR;
    return 2;
  }
  return 0;
}

/* snapshots (FMI FMUstate handles): allocated with the master's memory functions */
static fmu_snapshot* fmu_snapshot_of(const fmu_t* s, void* handle) {
  fmu_snapshot* z = (fmu_snapshot*)handle;
  if (!z || memcmp(z->magic, fmu_snapshot_magic, sizeof z->magic) != 0) {
    fmu_error(s, "this is not an FMU state made by fmiGetFMUstate of an elgen FMU");
    return NULL;
  }
  return z;
}

/* *handle: NULL (a new snapshot) or an existing one to overwrite; 0 on success */
static int fmu_snapshot_take(fmu_t* s, void** handle) {
  fmu_snapshot* z = NULL;
  const size_t size = fmu_state_size(s);
  if (*handle) {
    if (!(z = fmu_snapshot_of(s, *handle))) return 1;
  } else {
    z = (fmu_snapshot*)s->alloc(1, sizeof *z);
    if (!z) { fmu_error(s, "out of memory for an FMU state"); return 1; }
    memset(z, 0, sizeof *z);
    memcpy(z->magic, fmu_snapshot_magic, sizeof z->magic);
  }
  if (z->size != size) {
    unsigned char* b = (unsigned char*)s->alloc(1, size);
    if (!b) {
      if (!*handle) s->dealloc(z);
      fmu_error(s, "out of memory for an FMU state of %zu bytes", size);
      return 1;
    }
    if (z->bytes) s->dealloc(z->bytes);
    z->bytes = b;
    z->size = size;
  }
  if (fmu_state_write(s, z->bytes, z->size) != 0) {
    if (!*handle) { s->dealloc(z->bytes); s->dealloc(z); }
    return 1;
  }
  *handle = z;
  return 0;
}

static void fmu_snapshot_free(fmu_t* s, void** handle) {
  fmu_snapshot* z = (fmu_snapshot*)*handle;
  if (!z) return;
  if (z->bytes) s->dealloc(z->bytes);
  memset(z->magic, 0, sizeof z->magic);
  s->dealloc(z);
  *handle = NULL;
}
