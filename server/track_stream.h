// The frame loop of one TrackStream: frames are read on their own thread into a one-frame mailbox
// (a newer frame replaces a waiting one, which is dropped and counted), and the handler's thread
// tracks the latest and answers. Memory stays flat however fast frames come.
#ifndef RECOGNITION_SERVER_TRACK_STREAM_H_
#define RECOGNITION_SERVER_TRACK_STREAM_H_

#include <grpcpp/server_context.h>
#include <grpcpp/support/sync_stream.h>

#include "absl/status/status.h"
#include "recognition/v1/recognition.grpc.pb.h"
#include "server/admission_gate.h"
#include "server/model_family.h"
#include "vision/stop.h"

namespace server {

using TrackServerStream =
    grpc::ServerReaderWriter<recognition::v1::TrackResponse, recognition::v1::TrackRequest>;

// Serves `stream` after its first message `first` (whose frame, if any, is the first processed)
// until the client half-closes (OK, after answering the latest frame), `stop` asks (CANCELLED) or
// the tracker fails. Each frame passes `gate`; a frame the gate turns away, or one the tracker
// cannot use, gets a TRACK_STATE_FRAME_ERROR response and the stream goes on.
absl::Status ServeTrackStream(grpc::ServerContext& context, TrackServerStream& stream,
                              recognition::v1::TrackRequest first, FrameTracker& tracker,
                              AdmissionGate& gate, const vision::StopRequested& stop);

}  // namespace server

#endif  // RECOGNITION_SERVER_TRACK_STREAM_H_
