// glibc heap settings for a process that serves recognition: recognition-server runs with them,
// and so do the benches that time it, so that their figures are the server's.
#ifndef RECOGNITION_SERVER_HEAP_H_
#define RECOGNITION_SERVER_HEAP_H_

namespace server {

// Call once at the start of main, before other threads. It
// - keeps freed image buffers in the heap (mmap threshold 64 MiB, trim threshold 256 MiB): by
//   default glibc hands every buffer above 128 KiB back to the kernel, and faulting its pages in
//   again on the next request cost more than the scale space itself (a 512x384 scene: 20 ms with
//   the default, 3 ms with these);
// - caps the malloc arenas at one a core, unless MALLOC_ARENA_MAX is set: glibc gives threads an
//   arena each, up to 8 a core, and each keeps what was freed in it. A stream's detections run on
//   threads of their own: over the stream bench's second flood (2,000 frames) a server grew by
//   13-110 MB, by 0.4-6.7 MB with the cap (docs/results.md, TrackStream).
void ConfigureHeapForServing();

}  // namespace server

#endif  // RECOGNITION_SERVER_HEAP_H_
