// Starting weights for training from one of our checkpoints (internal header: includes torch).
#pragma once

#include <filesystem>
#include <string>

#include "train_export/torch/yolo_net.h"

namespace cad2skill::train_export {

// Loads the EMA weights of `checkpoint` into `net`, whatever the checkpoint's class count: every
// tensor whose name and shape match is copied (the backbone, the neck, the box and angle
// branches, and the class branch but for its last convolution when the class counts differ);
// the rest keep their initial values. A checkpoint of another model scale (`model`, as in
// ModelScale) or not ours is refused with an error naming the file. Returns how many tensors
// were left at their initial values (0 when the class counts agree).
int LoadStartWeights(YoloObbImpl& net, const std::filesystem::path& checkpoint,
                     const std::string& model);

}  // namespace cad2skill::train_export
