#pragma once
// Small pieces the studio's views and background jobs share (private to skelfit_app).

#include <QVTKOpenGLNativeWidget.h>
#include <vtkRenderWindow.h>

#include <QCoreApplication>
#include <QEvent>
#include <QFutureWatcher>
#include <QMouseEvent>
#include <QObject>
#include <QPoint>
#include <QTimer>
#include <functional>
#include <utility>

namespace skelfit::app::detail {

/// Tells a click (left press and release without moving more than `slop` pixels) from a drag.
class ClickTracker {
 public:
  explicit ClickTracker(int slop) : slop_(slop) {}

  /// Feeds an event of the watched widget; true when it completes a click, whose position (in
  /// the widget's logical pixels) is then set.
  bool isClick(const QEvent* event, QPoint* position) {
    if (event->type() == QEvent::MouseButtonPress) {
      const auto* mouse = static_cast<const QMouseEvent*>(event);
      pressed_ = mouse->button() == Qt::LeftButton;
      pressPosition_ = mouse->pos();
    } else if (event->type() == QEvent::MouseButtonRelease && pressed_) {
      const auto* mouse = static_cast<const QMouseEvent*>(event);
      pressed_ = false;
      if ((mouse->pos() - pressPosition_).manhattanLength() <= slop_) {
        *position = mouse->pos();
        return true;
      }
    }
    return false;
  }

 private:
  int slop_;
  QPoint pressPosition_;
  bool pressed_ = false;
};

/// Renders a VTK widget's window now, when the widget is shown.
inline void renderVtkWidget(QVTKOpenGLNativeWidget* widget, vtkRenderWindow* window) {
  if (!widget->isVisible()) return;
  window->Render();
  widget->update();
}

/// Runs a render once on the next event-loop pass, however often it is asked for before.
class RenderScheduler {
 public:
  RenderScheduler(QObject* context, std::function<void()> render)
      : context_(context), render_(std::move(render)) {}

  void schedule() {
    if (pending_) return;
    pending_ = true;
    QTimer::singleShot(0, context_, [this] {
      pending_ = false;
      render_();
    });
  }

 private:
  QObject* context_;
  std::function<void()> render_;
  bool pending_ = false;
};

/// Blocks until a background job that reports through the event loop has reported: waits for the
/// watcher's future and pumps events while `busy` stays true (a finished job may start another).
template <typename T>
void waitForReport(QFutureWatcher<T>* watcher, const bool& busy) {
  while (busy) {
    watcher->waitForFinished();
    QCoreApplication::processEvents(QEventLoop::AllEvents, 50);
  }
}

}  // namespace skelfit::app::detail
