#include "client/lib/async_session.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "proto/wire/frame_conversion.h"

namespace mocap::client {

AsyncSession::AsyncSession(std::string server, Listener* listener)
    : server_(std::move(server)), listener_(listener) {}

std::unique_ptr<AsyncSession> AsyncSession::Start(RefinerClient& client, grpc::CompletionQueue* cq,
                                                  const v1::SessionOpen& open, Listener* listener) {
  std::unique_ptr<AsyncSession> session(new AsyncSession(client.server(), listener));
  AsyncSession& s = *session;
  client.PrepareContext(s.context_);
  *s.open_request_.mutable_open() = open;
  s.stream_ = client.stub_->PrepareAsyncRefine(&s.context_, cq);
  s.started_ = true;
  ++s.in_flight_;
  s.stream_->StartCall(&s.start_tag_);
  return session;
}

void AsyncSession::Send(uint64_t sequence, const motion::Frame& frame) {
  if (broken_ || close_requested_ || finishing_ || ended_) return;
  if (opened_ && !write_in_flight_ && queue_.empty()) {
    // The common case: straight onto the wire, no queue entry. Write
    // serialises at once, so writing_ is free again when it returns.
    wire::FrameToProto(sequence, frame, writing_.mutable_frame());
    WriteFrame();
    return;
  }
  wire::FrameToProto(sequence, frame, queue_.emplace_back().mutable_frame());
}

void AsyncSession::Send(v1::Frame frame) {
  if (broken_ || close_requested_ || finishing_ || ended_) return;
  *queue_.emplace_back().mutable_frame() = std::move(frame);
  MaybeWrite();
}

void AsyncSession::Close() {
  if (close_requested_) return;
  close_requested_ = true;
  MaybeWrite();
}

void AsyncSession::Cancel() {
  context_.TryCancel();
  // A deferred read (see kRead) is what brings the end back.
  if (call_started_ && !read_in_flight_ && !finishing_ && !ended_) StartRead();
}

void AsyncSession::Dispatch(void* tag, bool ok) {
  Tag* t = static_cast<Tag*>(tag);
  t->session->Handle(t->op, ok);
}

void AsyncSession::Handle(Op op, bool ok) {
  --in_flight_;
  switch (op) {
    case Op::kStart:
      if (!ok) {
        broken_ = true;
        StartFinish();
        return;
      }
      call_started_ = true;
      write_in_flight_ = true;
      ++in_flight_;
      stream_->Write(open_request_, &write_tag_);
      StartRead();
      return;
    case Op::kRead:
      read_in_flight_ = false;
      if (!ok) {
        // The server finished (or the stream broke): the status follows.
        StartFinish();
        return;
      }
      if (!opened_ && !bad_first_) {
        if (reading_.has_opened()) {
          opened_ = true;
          listener_->OnOpened(*this, reading_.opened());
          MaybeWrite();
        } else {
          bad_first_ = true;
          context_.TryCancel();
        }
      } else if (!bad_first_) {
        if (reading_.has_result()) --unanswered_;
        listener_->OnResponse(*this, reading_);
      }
      reading_.Clear();
      // Every frame written has its result and the listener sent nothing:
      // the next read waits for the next frame (WriteFrame), so that its
      // flow-control update rides with that frame instead of costing a
      // sendmsg (and the server a wake-up) of its own now.
      if (!read_in_flight_ &&
          !(opened_ && !bad_first_ && unanswered_ <= 0 && !close_requested_ && !broken_)) {
        StartRead();
      }
      return;
    case Op::kWrite:
      write_in_flight_ = false;
      if (!ok) {
        // The stream broke; the read side reports how.
        broken_ = true;
        queue_.clear();
        return;
      }
      MaybeWrite();
      return;
    case Op::kWritesDone:
      write_in_flight_ = false;
      return;
    case Op::kFinish: {
      ended_ = true;
      absl::Status status;
      if (bad_first_) {
        status = absl::InternalError(absl::StrCat(
            "server ", server_, ": answered SessionOpen with something other than SessionOpened"));
      } else if (!status_.ok()) {
        status = SessionError(server_, status_, opened_ ? "session" : "opening the session");
      } else if (!opened_) {
        status = absl::InternalError(
            absl::StrCat("server ", server_, ": the stream ended before the session opened"));
      }
      listener_->OnEnded(*this, status);
      return;
    }
  }
}

void AsyncSession::MaybeWrite() {
  if (write_in_flight_ || broken_ || !opened_ || finishing_ || ended_) return;
  if (!queue_.empty()) {
    writing_ = std::move(queue_.front());
    queue_.pop_front();
    WriteFrame();
    return;
  }
  if (close_requested_ && !writes_done_started_) {
    if (!read_in_flight_) StartRead();  // the remaining responses and the end
    writes_done_started_ = true;
    write_in_flight_ = true;
    ++in_flight_;
    stream_->WritesDone(&writes_done_tag_);
  }
}

void AsyncSession::WriteFrame() {
  write_in_flight_ = true;
  ++in_flight_;
  ++unanswered_;
  stream_->Write(writing_, &write_tag_);
  // The deferred read (see kRead) right behind the frame: its flow-control
  // update reaches the server with the frame, in the same wake-up.
  if (!read_in_flight_) StartRead();
}

void AsyncSession::StartRead() {
  read_in_flight_ = true;
  ++in_flight_;
  stream_->Read(&reading_, &read_tag_);
}

void AsyncSession::StartFinish() {
  if (finishing_) return;
  finishing_ = true;
  ++in_flight_;
  stream_->Finish(&status_, &finish_tag_);
}

}  // namespace mocap::client
