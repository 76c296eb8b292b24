// Checks that lcm-spy would decode the twin's messages with the generated jar on its class path:
// lcm-spy's own type database (lcm.spy.LCMTypeDatabase, which scans the class path with
// lcm.util.ClassDiscoverer as lcm-spy does at start-up) must find each named class by its fingerprint,
// and each FILE (one encoded LCM message, fingerprint first) must decode to the class its fingerprint
// names, as lcm-spy decodes a message it receives. Headless: no window is opened.
//
//   java -Djava.awt.headless=true -cp lcm.jar:trunk_lcm.jar:DIR SpyTypesCheck CLASS... [--decode FILE...]
// Prints "found CLASS FINGERPRINT" and "decoded FILE CLASS utime=N"; exits 1 on the first miss.
import java.io.DataInputStream;
import java.io.FileInputStream;
import java.nio.ByteBuffer;
import java.nio.file.Files;
import java.nio.file.Paths;

public class SpyTypesCheck {
  public static void main(String[] args) throws Exception {
    lcm.spy.LCMTypeDatabase db = new lcm.spy.LCMTypeDatabase();
    boolean decode = false;
    for (String arg : args) {
      if (arg.equals("--decode")) {
        decode = true;
        continue;
      }
      if (!decode) {
        Class<?> cls = Class.forName(arg);
        long fingerprint = cls.getField("LCM_FINGERPRINT").getLong(null);
        Class<?> found = db.getClassByFingerprint(fingerprint);
        if (found == null || !found.getName().equals(arg)) {
          System.out.println("missing " + arg + ": lcm-spy's type database does not know it");
          System.exit(1);
        }
        System.out.printf("found %s %016x%n", arg, fingerprint);
      } else {
        byte[] data = Files.readAllBytes(Paths.get(arg));
        long fingerprint = ByteBuffer.wrap(data, 0, 8).getLong();
        Class<?> cls = db.getClassByFingerprint(fingerprint);
        if (cls == null) {
          System.out.printf("undecodable %s: no class has fingerprint %016x%n", arg, fingerprint);
          System.exit(1);
        }
        try (DataInputStream in = new DataInputStream(new FileInputStream(arg))) {
          Object msg = cls.getConstructor(java.io.DataInput.class).newInstance(in);
          System.out.printf("decoded %s %s utime=%d%n", arg, cls.getName(), cls.getField("utime").getLong(msg));
        }
      }
    }
  }
}
